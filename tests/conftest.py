"""Shared fixtures: one EGL context per test session, checked for GL errors after each
test that used it; helpers to require ../shared data (skip locally, fail in CI)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from delegate.gl.shaders import ProgramCache

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HDJADE_SHARED") or REPO.parent / "shared")
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
_SHARED_SKIPS: list[str] = []   # tests skipped for want of ../shared (one summary line)


def require(condition: bool, reason: str):
    """Skip on a user's machine, fail in CI (CI=true) when a prerequisite is absent."""
    if condition:
        return
    if IN_CI:
        pytest.fail(f"required in CI: {reason}")
    pytest.skip(reason)


def require_module(name: str):
    """The module ``name``, imported; absent, as ``require`` (fail in CI, where ``.ci/run``
    installs every test dependency, instead of ``pytest.importorskip``'s silent skip)."""
    import importlib
    try:
        return importlib.import_module(name)
    except ImportError as e:
        require(False, f"{name} is not installed ({e})")


def shared_asset(relative: str) -> Path:
    """A file of ../shared/assets; absent, the test fails in CI and is skipped elsewhere,
    and the run ends with one line saying how many were skipped and why."""
    path = SHARED / "assets" / relative
    if not path.exists() and not IN_CI:
        _SHARED_SKIPS.append(relative)
    require(path.exists(), f"../shared/assets/{relative} not present")
    return path


def pytest_terminal_summary(terminalreporter):
    if _SHARED_SKIPS:
        terminalreporter.write_line(
            f"hdjade: {len(_SHARED_SKIPS)} test(s) skipped: the shared assets are missing "
            f"({SHARED / 'assets'} not found; clone them next to the repository, or set "
            "HDJADE_SHARED); with CI=true they fail instead")


@pytest.fixture(scope="session", autouse=True)
def private_cache_dir(tmp_path_factory):
    """Decimated-proxy cache (render/proxy_cache.py) in a session folder, not ~/.cache."""
    previous = os.environ.get("HDJADE_CACHE_DIR")
    os.environ["HDJADE_CACHE_DIR"] = str(tmp_path_factory.mktemp("hdjade-cache"))
    yield
    if previous is None:
        os.environ.pop("HDJADE_CACHE_DIR", None)
    else:
        os.environ["HDJADE_CACHE_DIR"] = previous


@pytest.fixture(scope="session")
def gl_context():
    from delegate.gl.context import create_context
    ctx = create_context()
    yield ctx
    ctx.release()


@pytest.fixture(scope="module")
def program_cache(gl_context):
    """A ProgramCache per test module on the session context."""
    programs = ProgramCache(gl_context)
    yield programs
    programs.release()


@pytest.fixture
def ctx(gl_context):
    from delegate.gl.context import make_current
    make_current(gl_context)  # a test may have created (and made current) its own context
    _ = gl_context.error  # reading the error flag resets it
    yield gl_context
    assert gl_context.error == "GL_NO_ERROR"


@pytest.fixture
def renderer_factory(ctx, request):
    """Renderers sharing the session context; closed after the test. A test module's
    ``RENDER_DEFAULTS`` (a dict of settings) applies under the test's own."""
    from delegate.render.renderer import Renderer
    from delegate.settings import RenderSettings
    made = []
    defaults = getattr(request.module, "RENDER_DEFAULTS", {})

    def make(**settings):
        r = Renderer(RenderSettings(**{**defaults, **settings}), ctx=ctx)
        made.append(r)
        return r
    yield make
    for r in made:
        r.close()
