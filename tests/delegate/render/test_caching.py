"""Do no more than a frame needs: caches and dirty tracking across frames."""

import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdShade

from delegate import scenes
from delegate.api import StageRenderer
from delegate.geometry.camera_math import look_at

from .usd_scenes import add_sphere, add_translucent, new_stage

# the model's passes, not the plan's (tests/delegate/translucency)
SMALL = {"width": 24, "shadow_map_size": 128, "cube_face_size": 8, "pixel_samples": 1,
         "tsm_size": 64, "quality": "final"}
# the light-dependent passes of each translucency model (tsm: one capture per light)
EXPENSIVE = {"tsm": ("shadow", "tsm_capture"), "banterle": ("shadow", "accumulate", "sh_project")}
MODELS = pytest.mark.parametrize("model", tuple(EXPENSIVE))


def static_scene():
    stage = new_stage()
    add_sphere(stage, subdivisions=3)
    add_translucent(stage, "/World/sphere")
    scenes.distant_light(stage, "/World/back", [0.2, 0.3, -1.0], 3.0)
    return stage


def orbit_camera(stage, frames=10):
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(12.0)
    cam.CreateVerticalApertureAttr(12.0)
    op = cam.AddTransformOp()
    for f in range(1, frames + 1):
        a = np.radians(4.0 * f)
        m = look_at([8 * np.sin(a), 0, 8 * np.cos(a)], [0, 0, 0], [0, 1, 0])
        op.Set(Gf.Matrix4d(m.T.tolist()), f)


@MODELS
def test_camera_only_shot_runs_expensive_passes_once(ctx, model):
    stage = static_scene()
    orbit_camera(stage)
    with StageRenderer(stage, "/World/main_cam", ctx=ctx, translucency_model=model, **SMALL) as r:
        stats = [r.render(t).stats for t in range(1, 11)]
    assert all(stats[0]["passes"][p] == 1 for p in EXPENSIVE[model])
    assert stats[0]["uploads"] > 0
    for s in stats[1:]:
        assert all(s["passes"].get(p, 0) == 0 for p in EXPENSIVE[model]), s["passes"]
        assert s["uploads"] == 0 and s["passes"]["forward"] == 1


@MODELS
def test_light_only_animation_reruns_shadow_and_accumulation_without_mesh_uploads(ctx, model):
    stage = static_scene()
    scenes.camera(stage, [0, 0, 8], [0, 0, 0], aperture_mm=(12.0, 12.0))
    rot = UsdGeom.Xformable(stage.GetPrimAtPath("/World/back")).AddRotateYOp(opSuffix="spin")
    for f in range(1, 5):
        rot.Set(3.0 * f, f)
    with StageRenderer(stage, "/World/main_cam", ctx=ctx, translucency_model=model, **SMALL) as r:
        frames = [r.render(t, aovs=("color", "translucency")) for t in range(1, 5)]
    for f in frames[1:]:
        assert all(f.stats["passes"][p] == 1 for p in EXPENSIVE[model])
        assert f.stats["uploads"] == 0
    assert not np.array_equal(frames[1]["translucency"], frames[2]["translucency"])


@MODELS
def test_deforming_shot_reaccumulates_and_thickness_changes(ctx, model):
    stage = static_scene()
    scenes.camera(stage, [0, 0, 8], [0, 0, 0], aperture_mm=(12.0, 12.0))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/sphere"))
    base = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    for f in range(1, 4):  # squash along z: the back-lit thickness shrinks
        mesh.GetPointsAttr().Set((base * [1, 1, 1.0 - 0.2 * f]).astype(np.float32).tolist(), f)
    with StageRenderer(stage, "/World/main_cam", ctx=ctx, translucency_model=model, **SMALL) as r:
        frames = [r.render(t, aovs=("color", "thickness")) for t in range(1, 4)]
    for f in frames:
        assert all(f.stats["passes"][p] == 1 for p in EXPENSIVE[model])
    d = [f["thickness"][12, 12, 0] for f in frames]
    assert d[0] > d[1] > d[2] > 0
    # chord of the squashed sphere (semi-axis c along z) from its front pole towards the light
    u = np.array([0.2, 0.3, -1.0]) / np.linalg.norm([0.2, 0.3, -1.0])
    chords = [-2 * u[2] / c / (u[0] ** 2 + u[1] ** 2 + u[2] ** 2 / c ** 2) for c in (0.8, 0.6, 0.4)]
    # the shadow bias (lights.glsl) is subtracted from d, so acne never reaches the glow
    texel = 2 * np.sqrt(3.0) / SMALL["shadow_map_size"]
    slope = np.sqrt(1 - u[2] ** 2) / abs(u[2])
    bias = texel * (1.5 * (1 + slope) + 1 * slope)
    np.testing.assert_allclose(d, np.array(chords) - bias, atol=texel)
    assert all(f.stats["uploads"] >= 1 for f in frames[1:])


@MODELS
def test_editing_one_material_input_resyncs_only_that_material(ctx, model):
    stage = static_scene()
    add_sphere(stage, "/World/other", centre=(3, 0, 0), subdivisions=2)
    add_translucent(stage, "/World/other", preset="skin1")
    scenes.camera(stage, [0, 0, 12], [1.5, 0, 0], aperture_mm=(20.0, 10.0))
    with StageRenderer(stage, "/World/main_cam", ctx=ctx, translucency_model=model, **SMALL) as r:
        first = r.render(0.0)
        shader = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/sphere/Translucent"))
        shader.GetInput("sigmaA").Set(Gf.Vec3f(0.5, 0.5, 0.5))
        edited = r.render(0.0)
    assert first.stats["uploads"] > 0
    assert edited.stats["synced_prims"] == 1
    assert edited.stats["uploads"] == 0
    assert edited.stats["passes"].get("shadow", 0) == 0
    if model == "banterle":
        assert edited.stats["passes"]["accumulate"] == 1  # only the edited prim re-accumulates
    else:
        assert edited.stats["passes"]["tsm_capture"] == 1  # the capture holds both prims


def test_frames_in_one_process_equal_fresh_renderers(ctx):
    stage = static_scene()
    orbit_camera(stage, 3)
    with StageRenderer(stage, "/World/main_cam", ctx=ctx, **SMALL) as r:
        warm = [r.render(t, aovs=("color", "translucency"))["color"] for t in (1, 2, 3)]
    for t, img in zip((1, 2, 3), warm):
        with StageRenderer(stage, "/World/main_cam", ctx=ctx, **SMALL) as cold:
            np.testing.assert_allclose(cold.render(t)["color"], img, rtol=0, atol=1e-6)
