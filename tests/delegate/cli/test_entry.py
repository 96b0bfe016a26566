"""The console entry (``delegate.cli.entry``): dispatch as ``main``, the fast exit's output
equal to the ordinary exit's, and what the record path does not import."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from delegate.cli import entry
from delegate.io.exr import read_exr

REPO = Path(__file__).resolve().parents[3]
SCENE = REPO / "scenes" / "lambert_sphere.usda"
# never on the record path (service, reference renderer, benches, mesh tools, web stack)
HEAVY = ("service", "mitsuba", "fastapi", "uvicorn", "huey", "sqlalchemy", "trimesh",
         "scipy", "delegate.reference", "delegate.bench", "OpenImageIO", "matplotlib",
         "numpy.ma", "numpy.polynomial",     # numpy's lazy submodules: ~25 ms of start-up
         # only for stages that have them: skeletons (UsdSkel's import and schema set-up,
         # ~12 ms), MaterialX networks (~5 ms of our readers)
         "pxr.UsdSkel", "delegate.usd.mtlx_graph", "delegate.usd.mtlx_surface",
         "delegate.usd.mtlx_document", "delegate.usd.mtlx_library")
# header entries that measure the run rather than describe the frame
RUN_DEPENDENT = ("hdjade:renderTimeMs",)


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], check=False, capture_output=True,
                          text=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO), **env),
                          timeout=300)


def _heavy_loaded(code: str, **env) -> list[str]:
    r = _python(code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))", **env)
    assert r.returncode == 0, r.stderr
    loaded = json.loads(r.stdout.strip().splitlines()[-1])
    return [m for m in loaded if any(m == h or m.startswith(h + ".") for h in HEAVY)]


def test_import_delegate_imports_nothing_heavy():
    assert _heavy_loaded("import delegate") == []


@pytest.mark.gl
@pytest.mark.parametrize("scene", ["lambert_sphere.usda", "marble_sphere.usda"])
def test_record_imports_nothing_heavy(tmp_path, scene):
    """A farm node's second frame: the first warmed the measure and proxy caches (a new
    mesh's first measure decimates it with fast_simplification and scipy: once per mesh)."""
    out = tmp_path / "o.exr"
    code = (f"from delegate.cli.main import main\n"
            f"assert main(['record', {str(REPO / 'scenes' / scene)!r}, {str(out)!r}, "
            f"'-w', '16']) == 0")
    cache = {"HDJADE_CACHE_DIR": str(tmp_path / "cache")}
    assert _python(code, **cache).returncode == 0
    out.unlink()
    assert _heavy_loaded(code, **cache) == []
    assert out.is_file()


@pytest.mark.gl
def test_the_start_up_floor_is_work_every_record_does(tmp_path):
    """bench startup's floor probe loads nothing a record of a translucent frame does not
    (else the floor would not be a floor), and it runs."""
    from delegate.bench.startup import FLOOR_PROBE
    out = tmp_path / "o.exr"
    code = (f"from delegate.cli.main import main\n"
            f"assert main(['record', {str(REPO / 'scenes' / 'marble_sphere.usda')!r}, "
            f"{str(out)!r}, '-w', '16']) == 0\n"
            "import sys, json\nprint(json.dumps(sorted(sys.modules)))")
    r = _python(code)
    assert r.returncode == 0, r.stderr
    loaded = set(json.loads(r.stdout.strip().splitlines()[-1]))
    probe = subprocess.run([sys.executable, "-c", FLOOR_PROBE.replace(
        "os._exit(0)", "import json; print(json.dumps(sorted(sys.modules))); os._exit(0)"),
        str(SCENE)], check=False, capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr
    floor = set(json.loads(probe.stdout.strip().splitlines()[-1]))
    assert {"numpy", "moderngl", "OpenEXR", "pxr.Usd", "pxr.UsdShade"} <= floor
    assert floor - loaded == set()


def test_command_of_matches_main():
    assert entry.command_of(["-v", "record", "a.usda", "b.exr"]) == "record"
    assert entry.command_of(["--version"]) is None
    assert entry.command_of(["bench", "startup"]) == "bench"


def test_run_dispatches_to_main_and_returns_its_code(monkeypatch):
    seen = []
    import delegate.cli.main as cli_main
    monkeypatch.setattr(cli_main, "main", lambda argv: seen.append(argv) or 3)
    monkeypatch.setattr(entry, "fast_exit", lambda rc: pytest.fail("fast exit off record"))
    assert entry.run(["scenes", "list"]) == 3
    assert seen == [["scenes", "list"]]


def test_run_leaves_by_fast_exit_after_record(monkeypatch):
    import delegate.cli.main as cli_main
    monkeypatch.setattr(cli_main, "main", lambda argv: 0)
    exits = []
    monkeypatch.setattr(entry, "fast_exit", exits.append)
    monkeypatch.delenv(entry.NO_FAST_EXIT_ENV, raising=False)
    entry.run(["record", "a.usda", "b.exr"])
    assert exits == [0]
    monkeypatch.setenv(entry.NO_FAST_EXIT_ENV, "1")
    assert entry.run(["record", "a.usda", "b.exr"]) == 0 and exits == [0]


def test_limit_threads_respects_the_callers_choice():
    env = {"OPENBLAS_NUM_THREADS": "4"}
    entry.limit_threads(env) if "numpy" not in sys.modules else None
    assert env["OPENBLAS_NUM_THREADS"] == "4"
    r = _python("import os, sys\nfrom delegate.cli import entry\nentry.limit_threads()\n"
                "print(os.environ.get('OPENBLAS_NUM_THREADS'))")
    assert r.stdout.strip() == "1"


def _record_cli(out: Path, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "delegate", "record", str(SCENE), str(out),
                           "-w", "48", "--aovs", "color,depth,normal"], check=False,
                          capture_output=True, text=True, cwd=REPO, timeout=300,
                          env=dict(os.environ, PYTHONPATH=str(REPO), **env))


@pytest.mark.gl
def test_fast_exit_writes_the_same_frame_as_the_normal_exit(tmp_path):
    fast, normal = tmp_path / "fast.exr", tmp_path / "normal.exr"
    r_fast = _record_cli(fast)
    r_normal = _record_cli(normal, **{entry.NO_FAST_EXIT_ENV: "1"})
    assert r_fast.returncode == r_normal.returncode == 0, r_fast.stderr + r_normal.stderr
    assert "wrote 1 frame" in r_fast.stderr          # flushed before os._exit
    a, ha = read_exr(fast)
    b, hb = read_exr(normal)
    assert sorted(a) == sorted(b) and len(a) >= 7      # RGBA, Z, N.xyz
    for name in a:
        assert a[name].dtype == b[name].dtype
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert float(a["A"].max()) > 0.0                   # the sphere was drawn
    assert sorted(ha) == sorted(hb)
    for key in ha:
        if key not in RUN_DEPENDENT:
            assert str(ha[key]) == str(hb[key]), key
    assert not list(tmp_path.glob(".*.tmp*"))          # no temp file left behind
