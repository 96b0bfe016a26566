"""Bad material values are validated at sync, like bad geometry: one warning naming the
shader prim, the input and the value, and the value clamped or its default used (the
warning says which); ``--strict`` makes it an error and writes nothing. A job's render
warnings reach its log and each frame's ``warnings`` in the API — on both backends."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from delegate.errors import PrimDataError
from delegate.settings import RenderSettings
from delegate.shading.medium import surface_albedo
from delegate.usd.scene_delegate import UsdSceneDelegate
from service.shot import MARBLE_SIGMA_A, MARBLE_SIGMA_S, write_shot
from tests.delegate.usd.usd_helpers import bind, jade_shader, preview_material, quad

from ..conftest import service_env
from .conftest import Farm

pytestmark = [pytest.mark.timeout(240)]
NAN, INF = float("nan"), float("inf")
F, C = Sdf.ValueTypeNames.Float, Sdf.ValueTypeNames.Color3f


def _read(stage, strict=False):
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=strict))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)   # no raw numpy warnings
            return delegate.sync(0.0)[0]
    finally:
        delegate.close()


def _jade_stage(**inputs):
    stage = Usd.Stage.CreateInMemory()
    material = preview_material(stage, "/Looks/m")
    shader = jade_shader(stage, "/Looks/m/Jade", **inputs)
    material.CreateSurfaceOutput("jade").ConnectToSource(shader.GetOutput("surface"))
    bind(quad(stage).GetPrim(), material)
    return stage


@pytest.mark.parametrize("name, value, field, expected, says", [
    ("sigmaA", Gf.Vec3f(-1, -1, -1), "sigma_a", (0.0, 0.0, 0.0),
     "(-1, -1, -1) is outside [0, inf]; clamped to (0, 0, 0)"),
    ("sigmaS", Gf.Vec3f(NAN, 1, 1), "sigma_s", MARBLE_SIGMA_S,
     "(nan, 1, 1) is not finite; the default (2.19, 2.62, 3) used"),
    ("sigmaA", Gf.Vec3f(INF, 0, 0), "sigma_a", MARBLE_SIGMA_A,
     "(inf, 0, 0) is not finite; the default (0.0021, 0.0041, 0.0071) used"),
    ("ior", 0.0, "ior", 1.3, "0 must be > 0; the default 1.3 used"),
    ("ior", -2.0, "ior", 1.3, "-2 must be > 0; the default 1.3 used"),
    ("ior", INF, "ior", 1.3, "inf is not finite; the default 1.3 used"),
    ("diffuseColor", Gf.Vec3f(2, -1, 0.5), "diffuse_color", (1.0, 0.0, 0.5),
     "(2, -1, 0.5) is outside [0, 1]; clamped to (1, 0, 0.5)"),
])
def test_bad_jade_translucent_values_warn_once_and_are_replaced(name, value, field, expected,
                                                                says):
    snap = _read(_jade_stage(**{name: value}))
    got = getattr(snap.materials["/Looks/m"].translucent, field)
    assert np.allclose(got, expected, rtol=1e-6)
    mine = [w for w in snap.warnings if f"inputs:{name}" in w]
    assert mine == [f"</Looks/m/Jade>.inputs:{name}: {says}"]
    assert all(math.isfinite(x) for x in surface_albedo(snap.materials["/Looks/m"].translucent))
    with pytest.raises(PrimDataError) as strict:
        _read(_jade_stage(**{name: value}), strict=True)
    assert strict.value.prim_path == "/Looks/m/Jade"
    assert strict.value.attribute == f"inputs:{name}"


@pytest.mark.parametrize("name, type_name, value, field, expected", [
    ("roughness", F, 3.0, "roughness", 1.0), ("metallic", F, -0.5, "metallic", 0.0),
    ("opacity", F, NAN, "opacity", 1.0), ("ior", F, -1.0, "ior", 1.5),
    ("diffuseColor", C, Gf.Vec3f(0.2, NAN, 0.2), "diffuse_color", (0.18, 0.18, 0.18)),
    ("emissiveColor", C, Gf.Vec3f(-2, 4, 0), "emissive_color", (0.0, 4.0, 0.0)),
])
def test_bad_preview_surface_values_warn_once_and_are_replaced(name, type_name, value, field,
                                                               expected):
    stage = Usd.Stage.CreateInMemory()
    bind(quad(stage).GetPrim(), preview_material(stage, "/Looks/p", **{name: (type_name, value)}))
    snap = _read(stage)
    assert np.allclose(getattr(snap.materials["/Looks/p"].surface, field), expected)
    mine = [w for w in snap.warnings if f"inputs:{name}" in w]
    assert len(mine) == 1 and mine[0].startswith(f"</Looks/p/Preview>.inputs:{name}: ")


@pytest.fixture(scope="module")
def negative_sigma(tmp_path_factory):
    """The service's shot with the ball's JadeTranslucent sigmaA = -1."""
    from pxr import UsdShade
    shot = write_shot(tmp_path_factory.mktemp("neg") / "shot.usda", frames=2)
    stage = Usd.Stage.Open(str(shot))
    UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/marble/Translucent")).GetInput(
        "sigmaA").Set(Gf.Vec3f(-1, -1, -1))
    stage.Save()
    return shot


def _record(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "delegate", "record", *map(str, argv),
                           "-w", "32"], capture_output=True, text=True, env=service_env(),
                          timeout=180, check=False)


def test_record_strict_refuses_a_negative_sigma_naming_it(negative_sigma, tmp_path):
    """Before: exit 0, a black ball and raw numpy RuntimeWarnings."""
    run = _record(negative_sigma, tmp_path / "strict.exr", "--strict")
    assert run.returncode == 1, run.stderr
    assert run.stderr.strip() == ("hdjade: error: </World/Looks/marble/Translucent>."
                                  "inputs:sigmaA: (-1, -1, -1) is outside [0, inf]")
    assert not (tmp_path / "strict.exr").exists()
    run = _record(negative_sigma, tmp_path / "lenient.exr")
    assert run.returncode == 0 and (tmp_path / "lenient.exr").is_file()
    assert "inputs:sigmaA: (-1, -1, -1) is outside [0, inf]; clamped to (0, 0, 0)" in run.stderr
    assert "RuntimeWarning" not in run.stderr


@pytest.fixture(params=["sqlite", "postgresql"])
def warned_farm(request, tmp_path, shot_dir):
    db = None if request.param == "sqlite" else request.getfixturevalue("pg_database")
    farm = Farm(tmp_path, shot_dir, db_url=db)
    yield farm
    farm.close()


@pytest.mark.service
def test_render_warnings_reach_the_jobs_log_and_its_frames(warned_farm, negative_sigma):
    """Before: a job with a skipped mesh or a clamped value was simply 'done'."""
    from pxr import Vt
    farm = warned_farm
    scene = farm.inside / "warned.usda"
    layer = Sdf.Layer.CreateNew(str(scene))
    layer.subLayerPaths.append(str(negative_sigma))
    layer.Save()
    stage = Usd.Stage.Open(str(scene))
    bad = UsdGeom.Mesh.Define(stage, "/World/bad")             # NaN points: skipped
    bad.CreatePointsAttr(Vt.Vec3fArray([(NAN, 0, 0), (1, 0, 0), (0, 1, 0)]))
    bad.CreateFaceVertexCountsAttr([3])
    bad.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.Save()
    farm.config = farm.config.replace(input_roots=farm.config.input_roots +
                                      (str(negative_sigma.parent),))
    farm.jobs.config = farm.config
    job = farm.job(farm.submit(scene, "warned/f.####.exr", "1:2"))
    assert job["state"] == "done", job["error"]
    sigma = ("</World/Looks/marble/Translucent>.inputs:sigmaA: (-1, -1, -1) is outside "
             "[0, inf]; clamped to (0, 0, 0)")
    for frame in job["frames"]:
        assert sigma in frame["warnings"]
        assert any(w.startswith("</World/bad>.points:") and "prim skipped" in w
                   for w in frame["warnings"]), frame["warnings"]
    logged = [e["message"] for e in farm.events(job["id"], "warning")]
    assert logged.count(sigma) == 1                         # once per job, not per frame
    assert all(e["level"] == "warning" for e in farm.events(job["id"], "warning"))
