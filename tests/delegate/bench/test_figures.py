"""Figure cases at user sizes (delegate/bench/figures.py) and the figures-mode scoring:
the meshes, the authored stages and the scoring, with numbers."""

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdShade

from delegate.bench import figures as F
from delegate.bench.accuracy import method_overrides
from delegate.errors import SettingsError
from delegate.reference.metrics import RELMSE_EPSILON
from delegate.settings import RenderSettings
from delegate.shading.presets import PRESETS

from ...conftest import shared_asset


@pytest.fixture(params=sorted(F.FIGURES))
def figure(request):
    shared_asset(F.FIGURES[request.param].asset)
    return request.param


def _edge_counts(faces):
    e = np.sort(np.asarray(faces)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


def test_figure_mesh_is_one_closed_shell_of_the_requested_size(figure):
    tm = F.figure_mesh(figure)
    assert len(tm.split(only_watertight=False)) == 1
    counts = _edge_counts(tm.faces)
    assert (counts == 1).sum() == 0                  # no boundary edge: holes closed
    assert (counts > 2).mean() < 1e-3                # a few pinched edges at most
    assert np.max(tm.extents) == pytest.approx(F.FIGURES[figure].size_units, rel=1e-9)
    assert np.abs(tm.bounds.mean(axis=0)).max() < 1e-9 * F.FIGURES[figure].size_units
    assert tm.volume > 0                             # outward winding


def test_dragon_drops_its_floater_shells_but_keeps_the_body():
    raw = trimesh.load(str(shared_asset(F.FIGURES["dragon"].asset)), force="mesh", process=True)
    shells = trimesh.graph.connected_components(raw.face_adjacency,
                                                nodes=np.arange(len(raw.faces)))
    assert len(shells) > 1000                        # the VRIP floaters are there…
    kept = F.largest_shell(raw)
    assert len(kept.faces) == max(len(s) for s in shells)
    assert len(kept.faces) > 0.9 * len(raw.faces)    # …and the body is most of the scan


def test_figure_is_only_scaled_and_moved(figure):
    """Every vertex of the raw largest shell, scaled uniformly and translated, is a vertex
    of the figure (fans only add vertices): no deformation."""
    from scipy.spatial import cKDTree
    raw = F.largest_shell(trimesh.load(str(F.figure_asset_path(figure)), force="mesh",
                                       process=True))
    tm = F.figure_mesh(figure)
    s = F.FIGURES[figure].size_units / np.max(raw.extents)
    moved = (raw.vertices - raw.bounds.mean(axis=0)) * s
    dist, _ = cKDTree(tm.vertices).query(moved)
    assert dist.max() < 1e-6 * F.FIGURES[figure].size_units


def test_stage_round_trips_what_the_user_authored(tmp_path):
    shared_asset(F.FIGURES["bunny"].asset)
    path = F.figure_stage("bunny", "ketchup", "back", tmp_path / "b.usda",
                          color_source="diffuseColor")
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.1
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert stage.GetDefaultPrim().GetPath() == "/World"
    shader = UsdShade.Shader.Get(stage, f"{F.MATERIAL_PATH}/{F.SHADER_NAME}")
    def get(name):
        return shader.GetInput(name).Get()
    np.testing.assert_allclose(get("sigmaS"), PRESETS["ketchup"].sigma_s, rtol=1e-6)
    np.testing.assert_allclose(get("sigmaA"), PRESETS["ketchup"].sigma_a, rtol=1e-6)
    np.testing.assert_allclose(get("diffuseColor"), (0.8, 0.8, 0.8), rtol=1e-6)
    assert get("ior") == pytest.approx(1.3)
    assert get("colorSource") == "diffuseColor"
    materials = [p for p in stage.Traverse() if p.IsA(UsdShade.Material)]
    assert len(materials) == 1
    snap, camera, light = F.read_user_stage(path)
    trans = snap.material_of(snap.meshes[0]).translucent
    assert trans.mm_per_unit == pytest.approx(100.0)          # 0.1 m per unit
    view = camera.world_from_camera[:3, 2]                    # towards the camera
    assert np.degrees(np.arccos(light.to_light @ view)) == pytest.approx(133.0, abs=1e-4)
    assert light.irradiance[0] == pytest.approx(F.IRRADIANCE)
    assert camera.horizontal_aperture == pytest.approx(camera.vertical_aperture)


def test_no_color_source_unless_asked(tmp_path):
    shared_asset(F.FIGURES["bunny"].asset)
    stage = Usd.Stage.Open(str(F.figure_stage("bunny", "skin1", "front", tmp_path / "f.usda")))
    shader = UsdShade.Shader.Get(stage, f"{F.MATERIAL_PATH}/{F.SHADER_NAME}")
    assert not shader.GetInput("colorSource")


def test_camera_frames_the_figure_with_the_margin(figure, tmp_path):
    path = F.figure_stage(figure, "skin1", "front", tmp_path / "c.usda")
    snap, camera, light = F.read_user_stage(path)
    p = np.c_[snap.meshes[0].points, np.ones(len(snap.meshes[0].points))]
    cam = (p @ np.linalg.inv(camera.world_from_camera).T)[:, :3]
    ndc = np.abs(cam[:, :2] / -cam[:, 2:3]) / (camera.horizontal_aperture / 2
                                               / camera.focal_length)
    assert ndc.max() == pytest.approx(1.0 / F.FRAME_MARGIN, rel=1e-4)
    view = camera.world_from_camera[:3, 2]
    assert np.degrees(np.arccos(light.to_light @ view)) == pytest.approx(27.0, abs=1e-4)
    assert abs(light.to_light[1]) < 1e-9                       # same height as the camera


def test_method_overrides_name_a_missing_setting():
    base = RenderSettings(width=256)
    assert method_overrides(base, {"translucency": False}).translucency is False
    with pytest.raises(SettingsError, match="no_such_setting"):
        method_overrides(base, {"no_such_setting": 1})


def test_cli_parses_figures_flags():
    from delegate.cli.main import build_parser
    args = build_parser().parse_args(["bench", "accuracy", "--figures", "--spp", "64",
                                      "--cases", "bunny/back/skin1", "--no-render"])
    assert args.figures and args.spp == (64,) and args.no_render and args.out is None
    assert args.cases == "bunny/back/skin1"


def test_reference_order_is_the_requested_one():
    assert F.REFERENCE_ORDER[:4] == (("bunny", "back", "skin1", "null"),
                                     ("bunny", "front", "skin1", "null"),
                                     ("dragon", "back", "skin1", "null"),
                                     ("dragon", "front", "skin1", "null"))
    assert F.REFERENCE_ORDER[-2:] == (("bunny", "back", "skin1", "roughdielectric"),
                                      ("bunny", "front", "skin1", "roughdielectric"))
    assert len(F.REFERENCE_ORDER) == 14


def test_score_figure_subtracts_the_reference_noise():
    from delegate.bench.accuracy import score_figure
    from delegate.reference.render import Reference
    rng = np.random.default_rng(5)
    truth = rng.random((16, 16, 3))
    noise = rng.normal(0, 0.01, truth.shape)
    ref = Reference(truth, truth + noise, truth - noise, 64, None)
    ours = truth * 1.2
    cover = np.zeros((16, 16))
    cover[4:12] = 1.0
    s = score_figure(ours, ref, cover)
    def rel(a, b):
        return np.mean((a - b) ** 2 / (b ** 2 + RELMSE_EPSILON))
    noise_rel = rel(truth + noise, truth - noise) / 4
    assert s["noise_relmse"] == pytest.approx(noise_rel, rel=1e-9)
    assert s["relmse"] == pytest.approx(rel(ours, truth) - noise_rel, rel=1e-9)
    obj = cover > 0.5
    assert s["relmse_object"] == pytest.approx(
        rel(ours[obj], truth[obj]) - rel((truth + noise)[obj], (truth - noise)[obj]) / 4, rel=1e-9)
    assert s["object_pixels"] == 128
    np.testing.assert_allclose(s["mean_ratio"], 1.2, rtol=1e-12)
