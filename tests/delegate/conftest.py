"""Cached references from scenes/reference/: rendered here only when Mitsuba is importable
(each is ~1 s); otherwise skipped locally and a failure in CI with the regeneration command."""

import importlib.util

import pytest

from tests.conftest import REPO, require

REFERENCE_DIR = REPO / "scenes" / "reference"


@pytest.fixture(scope="session")
def cached_reference():
    from delegate.bench.reference_cases import reference_for
    from delegate.reference.render import MissingReference

    def get(name):
        can_render = importlib.util.find_spec("mitsuba") is not None
        try:
            return reference_for(name, REFERENCE_DIR, allow_render=can_render)
        except MissingReference as e:
            require(False, str(e))
    return get
