"""Fixtures shared by the delegate's tests: cached references from scenes/reference/
(rendered here only when Mitsuba is importable, each ~1 s; otherwise skipped locally and a
failure in CI with the regeneration command) and a small animated stage."""

import importlib.util

import pytest
from pxr import Gf, Usd, UsdGeom

from delegate import scenes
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


@pytest.fixture
def animated_usd(tmp_path):
    """A 2 cm sphere moving along x over frames 1–3, a sun and a camera, saved as usda."""
    path = tmp_path / "anim.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    sphere = UsdGeom.Sphere.Define(stage, "/World/ball")
    sphere.CreateRadiusAttr(1.0)
    op = sphere.AddTranslateOp()
    for f in (1, 2, 3):
        op.Set(Gf.Vec3d(f - 2.0, 0, 0), f)
    scenes.distant_light(stage, "/World/sun", [0.2, 0.5, 1.0], 2.0)
    scenes.camera(stage, [0, 0, 12], [0, 0, 0], aperture_mm=(30.0, 15.0))
    stage.GetRootLayer().Save()
    return path
