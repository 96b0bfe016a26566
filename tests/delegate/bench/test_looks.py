"""The look-dev suite (delegate/bench/looks.py): every case's stage, read back with pxr,
holds what the case says; the lights deliver the intended irradiance; the sky HDRI is the
generator's; the scores and bars; and the CLI scoring one case against its committed
reference."""

import json
import math

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdLux, UsdShade

from delegate.bench import figures as F
from delegate.bench import look_stage as LS
from delegate.bench import looks as LK
from delegate.shading.presets import PRESETS

from ...conftest import require, shared_asset

LIGHT_TYPES = {"distant": UsdLux.DistantLight, "sphere": UsdLux.SphereLight,
               "rect": UsdLux.RectLight, "disk": UsdLux.DiskLight, "spot": UsdLux.SphereLight,
               "dome": UsdLux.DomeLight}
CLI_CASE = "size_3cm"          # small and early in REFERENCE_ORDER


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    shared_asset(F.FIGURES[LK.BASE_FIGURE].asset)
    folder = tmp_path_factory.mktemp("looks")
    return {name: Usd.Stage.Open(str(LK.look_stage(name, folder / f"{name}.usda")))
            for name in LK.LOOK_CASES}


def _input(prim, name):
    return prim.GetAttribute(f"inputs:{name}").Get()


def _world(prim):
    return np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(
        Usd.TimeCode.Default())).T


def test_suite_has_the_cases_asked_for():
    names = set(LK.LOOK_CASES)
    assert 20 <= len(names) <= 25
    assert {"sphere_back", "dome_white", "floor_back", "size_3cm", "medium_chicken1",
            "medium_potato", "size_30cm", "size_1m"} <= names
    assert {f"medium_{m}" for m in ("skin1", "skin2", "marble", "ketchup", "chicken1",
                                    "chicken2", "potato", "wholemilk", "apple", "cream")} <= names
    assert sorted(LK.REFERENCE_ORDER) == sorted(names)
    assert LK.REFERENCE_ORDER[:7] == ("sphere_back", "dome_white", "floor_back", "size_3cm",
                                      "medium_chicken1", "medium_potato", "size_30cm")
    assert {c.group for c in LK.LOOK_CASES.values()} == set(LK.GROUPS)
    assert any(light.params.get("scale", 1.0) != 1.0 for c in LK.LOOK_CASES.values()
               for light in c.lights)


@pytest.mark.parametrize("name", list(LK.LOOK_CASES))
def test_stage_holds_what_the_case_says(stages, name):
    case, stage = LK.LOOK_CASES[name], stages[name]
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(case.meters_per_unit)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    shader = UsdShade.Shader.Get(stage, f"{F.MATERIAL_PATH}/{F.SHADER_NAME}")
    np.testing.assert_allclose(_input(shader.GetPrim(), "sigmaS"), PRESETS[case.medium].sigma_s,
                               rtol=1e-6)
    np.testing.assert_allclose(_input(shader.GetPrim(), "sigmaA"), PRESETS[case.medium].sigma_a,
                               rtol=1e-6)
    np.testing.assert_allclose(_input(shader.GetPrim(), "diffuseColor"), F.USER_DIFFUSE)
    assert _input(shader.GetPrim(), "ior") == pytest.approx(F.USER_IOR)
    lights = [p for p in stage.Traverse() if p.HasAPI(UsdLux.LightAPI)]
    assert len(lights) == len(case.lights)
    for prim, spec in zip(lights, case.lights):
        _check_light(prim, spec)
    assert stage.GetPrimAtPath("/World/floor").IsValid() == case.floor
    assert stage.GetPrimAtPath("/World/wall").IsValid() == case.wall
    assert stage.GetPrimAtPath("/World/sphere").IsValid() == bool(case.companion)
    assert UsdGeom.Camera(stage.GetPrimAtPath(F.CAMERA_PATH))


def _check_light(prim, spec):
    assert prim.IsA(LIGHT_TYPES[spec.kind]), (prim.GetPath(), spec.kind)
    p = spec.params
    if spec.kind == "dome":
        assert _input(prim, "intensity") == pytest.approx(p["intensity"])
        assert bool(_input(prim, "texture:file")) == ("texture" in p)
        rot = _world(prim)[:3, :3]
        angle = math.radians(p.get("rotate_y_deg", 0.0))
        np.testing.assert_allclose(rot @ [0, 0, 1], [math.sin(angle), 0, math.cos(angle)],
                                   atol=1e-9)
        return
    if spec.kind == "distant":
        m = _world(prim)
        np.testing.assert_allclose(m[:3, 2], np.asarray(p["to_light"]) /
                                   np.linalg.norm(p["to_light"]), atol=1e-9)
        assert _input(prim, "intensity") == pytest.approx(p.get("irradiance", F.IRRADIANCE))
        return
    assert _input(prim, "normalize") is True
    assert _input(prim, "intensity") == pytest.approx(p["intensity"])
    m = _world(prim)
    np.testing.assert_allclose(m[:3, 3], LS.orbit(*p["at"]), atol=1e-9)
    axis = -m[:3, 2] / np.linalg.norm(m[:3, 2])                    # UsdLux emits along −Z
    np.testing.assert_allclose(axis, -m[:3, 3] / np.linalg.norm(m[:3, 3]), atol=1e-9)
    scale = p.get("scale", 1.0)
    np.testing.assert_allclose(np.linalg.norm(m[:3, :3], axis=0), scale, rtol=1e-6)
    for attr in ("radius", "width", "height"):
        if attr in p:
            assert _input(prim, attr) == pytest.approx(p[attr])
    if spec.kind == "spot":
        assert prim.HasAPI(UsdLux.ShapingAPI) and _input(prim, "radius") == 0.0
        assert _input(prim, "shaping:cone:angle") == pytest.approx(p["cone_deg"])
        assert _input(prim, "shaping:cone:softness") == 0.0


def test_floor_wall_and_companion_as_authored(stages):
    shared = stages["corner_sphere"]
    ground = float(F.figure_mesh(LK.BASE_FIGURE).bounds[0, 1])
    floor = np.array(UsdGeom.Mesh(shared.GetPrimAtPath("/World/floor")).GetPointsAttr().Get())
    np.testing.assert_allclose(floor[:, 1], ground)
    np.testing.assert_allclose(np.ptp(floor, axis=0), [LS.FLOOR_SIZE, 0, LS.FLOOR_SIZE])
    wall = np.array(UsdGeom.Mesh(shared.GetPrimAtPath("/World/wall")).GetPointsAttr().Get())
    np.testing.assert_allclose(wall[:, 2], -LK.WALL_BEHIND)
    assert wall[:, 1].min() == pytest.approx(ground)
    grey = UsdShade.MaterialBindingAPI(shared.GetPrimAtPath("/World/floor")) \
        .ComputeBoundMaterial()[0]
    shader = UsdShade.Shader(grey.ComputeSurfaceSource()[0].GetPrim())
    np.testing.assert_allclose(shader.GetInput("diffuseColor").Get(), [LS.LAMBERT_GREY] * 3)
    assert shader.GetInput("useSpecularWorkflow").Get() == 1
    np.testing.assert_allclose(shader.GetInput("specularColor").Get(), 0.0)
    pair = stages["pair_sphere"]
    ball = UsdGeom.Sphere(pair.GetPrimAtPath("/World/sphere"))
    assert ball.GetRadiusAttr().Get() == pytest.approx(LK.COMPANION_RADIUS)
    centre = _world(ball.GetPrim())[:3, 3]
    assert centre[1] - LK.COMPANION_RADIUS == pytest.approx(ground)           # resting
    mat = UsdShade.MaterialBindingAPI(ball.GetPrim()).ComputeBoundMaterial()[0]
    jade = UsdShade.Shader.Get(pair, f"{mat.GetPath()}/Translucent")
    np.testing.assert_allclose(jade.GetInput("sigmaS").Get(), PRESETS[LK.COMPANION_MEDIUM].sigma_s,
                               rtol=1e-6)


def test_figure_is_the_undeformed_bunny(stages):
    pts = np.array(UsdGeom.Mesh(stages["sphere_back"].GetPrimAtPath("/World/bunny"))
                   .GetPointsAttr().Get())
    np.testing.assert_allclose(pts, F.figure_mesh(LK.BASE_FIGURE).vertices, atol=1e-6)
    sizes = {n: c.size_m for n, c in LK.LOOK_CASES.items() if c.group == "size"}
    assert sizes == {"size_3cm": 0.03, "size_30cm": 0.30, "size_1m": 1.0}


def test_lights_put_the_intended_irradiance_on_the_figure(tmp_path):
    """Through our reader: each local light's intensity J over d² at the figure's centre
    (the point approximation) lies around the figure suite's E = 3 W/m²."""
    shared_asset(F.FIGURES[LK.BASE_FIGURE].asset)
    for name in ("sphere_back", "sphere_key", "rect_key", "disk_top_scaled", "spot_key"):
        _, snap, _ = LK.look_case(name, tmp_path)
        light = snap.lights[0]
        E = np.asarray(light.intensity) / float(light.position @ light.position)
        np.testing.assert_allclose(E, F.IRRADIANCE, rtol=0.01, err_msg=name)


def test_medium_cases_are_the_figure_suites(tmp_path):
    """medium_skin1/marble/ketchup export the figure suite's bunny/back scenes exactly."""
    shared_asset(F.FIGURES[LK.BASE_FIGURE].asset)
    for m in F.MATERIALS:
        _, snap, cam = LK.look_case(f"medium_{m}", tmp_path)
        _, fsnap, fcam, _ = F.figure_case("bunny", "back", m, cache_dir=tmp_path / "f")
        assert F.reference_scene(snap, cam).digest() == F.reference_scene(fsnap, fcam).digest()


def test_sky_file_is_the_generator_output():
    from delegate.bench.sky import SKY_FILE, sky_latlong, sun_direction
    from delegate.io.texture_image import read_texture_image
    from delegate.shading.dome import latlong_uv
    require(SKY_FILE.is_file(), f"{SKY_FILE} is committed")
    stored = read_texture_image(str(SKY_FILE), "auto")[::-1, :, :3]
    made = sky_latlong()
    np.testing.assert_allclose(stored, made, rtol=1e-3, atol=1e-4)      # half precision
    u, v = latlong_uv(sun_direction())
    h, w = made.shape[:2]
    assert made[int(v * h), int(u * w)].min() > 100 * made.mean()      # the sun is there


def test_bars_with_numbers():
    from delegate.bench.look_score import bars

    def rec(rel, ratio):
        region = {"relmse": rel, "mean_ratio": ratio}
        return {"scores": {"frame": region, "figure": region}}
    ok = bars(rec(0.05, [1.0, 1.1, 0.9]), rec(0.2, [0.5] * 3), dome=False)["frame"]
    assert ok == {"relmse": True, "vs_direct": True, "ratio": True, "all": True}
    b = bars(rec(0.14, [1.3, 1.0, 1.0]), rec(0.2, [0.5] * 3), dome=False)["figure"]
    assert b == {"relmse": False, "vs_direct": False, "ratio": True, "all": False}
    dome = bars(rec(0.14, [1.3, 1.0, 1.0]), rec(1.0, [0.5] * 3), dome=True)["frame"]
    assert dome == {"relmse": True, "vs_direct": True, "ratio": False, "all": False}


def test_summary_row_per_case_with_its_ratio_and_failed_bars():
    from delegate.bench.look_report import look_summary
    from delegate.bench.look_score import bars

    def rec(method, rel, ratio):
        region = {"relmse": rel, "mean_ratio": ratio}
        return {"case": "c", "group": "local", "method": method,
                "scores": {"frame": region, "figure": region}}
    ours, base = rec("default", 0.05, [1.0, 1.5, 0.9]), rec("direct", 0.2, [0.5] * 3)
    ours["bars"] = bars(ours, base, dome=False)
    row = look_summary([ours, base]).splitlines()[2]
    assert row == "| local | c | 0.0500 / 0.2000 (0.25) | 1.00/1.50/0.90 | ✗ Σ |"


def test_score_look_regions_with_numbers():
    from delegate.bench.look_score import score_look
    from delegate.reference.metrics import RELMSE_EPSILON
    from delegate.reference.render import Reference
    rng = np.random.default_rng(4)
    truth = rng.random((16, 16, 3)) + 0.5
    noise = rng.normal(0, 0.01, truth.shape)
    ref = Reference(truth, truth + noise, truth - noise, 64, None)
    mask = np.zeros((16, 16), bool)
    mask[:8] = True
    ours = truth.copy()
    ours[mask] *= 1.5
    s = score_look(ours, ref, mask)

    def rel(a, b):
        return np.mean((a - b) ** 2 / (b ** 2 + RELMSE_EPSILON))

    fig_noise = rel((truth + noise)[mask], (truth - noise)[mask]) / 4
    assert s["figure"]["relmse"] == pytest.approx(rel(ours[mask], truth[mask]) - fig_noise)
    assert s["frame"]["relmse"] == pytest.approx(
        rel(ours, truth) - rel(truth + noise, truth - noise) / 4, rel=1e-9)
    assert s["frame"]["relmse"] < s["figure"]["relmse"]            # the rest is exact
    np.testing.assert_allclose(s["figure"]["mean_ratio"], 1.5, rtol=1e-12)
    assert s["figure"]["pixels"] == 128
    b = (ours[:8].reshape(1, 8, 2, 8, 3).mean(axis=(1, 3)), truth[:8].reshape(1, 8, 2, 8, 3)
         .mean(axis=(1, 3)))
    assert s["figure"]["relmse_binned"] == pytest.approx(
        rel(*b) - rel(*[(truth + k * noise)[:8].reshape(1, 8, 2, 8, 3).mean(axis=(1, 3))
                        for k in (1, -1)]) / 4)


@pytest.mark.gl
def test_cli_scores_one_case_against_its_committed_reference(tmp_path):
    from delegate.cli.main import main
    from delegate.reference.render import MissingReference
    shared_asset(F.FIGURES[LK.BASE_FIGURE].asset)
    try:
        LK.look_reference(CLI_CASE, allow_render=False)
    except MissingReference as e:
        require(False, f"the committed {CLI_CASE} reference: {e}")
    assert main(["bench", "accuracy", "--looks", "--cases", CLI_CASE, "--no-render",
                 "--out", str(tmp_path)]) == 0
    records = json.loads((tmp_path / "results.json").read_text())
    assert [r["method"] for r in records] == ["default", "direct"]
    direct = records[1]["scores"]
    for region in ("frame", "figure"):
        assert np.isfinite(direct[region]["relmse"]) and direct[region]["relmse"] > 0
    report = (tmp_path / "report.md").read_text()
    assert "relMSE ≤ 0.13" in report and "≤ 0.6 × the case's direct-only" in report
    assert f"| {CLI_CASE} |" in report and ("✓" in report or "✗" in report)
    assert (tmp_path / f"strip_{CLI_CASE}.png").is_file()
