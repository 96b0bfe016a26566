"""A stage without lights gets usdrecord's camera light; ``camera_light=False``
(``--disableCameraLight``) leaves it black."""

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, UsdLux

from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate

from ..usd.usd_helpers import bind, preview_material, quad
from .snapshots import ortho_camera

SIZE = 48
ALBEDO = 0.5


def lit_quad_stage(with_light: bool):
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    mesh = quad(stage, "/quad")                  # unit quad in XY facing +Z
    C3, INT = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Int
    bind(mesh.GetPrim(), preview_material(
        stage, "/Looks/lambert", diffuseColor=(C3, (ALBEDO,) * 3),
        specularColor=(C3, (0.0, 0.0, 0.0)), useSpecularWorkflow=(INT, 1)))
    if with_light:
        UsdLux.DistantLight.Define(stage, "/sun").CreateIntensityAttr(0.0)   # a dark sun
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    snap, _ = delegate.sync(0.0)
    delegate.close()
    return snap


@pytest.mark.parametrize("camera_light", [True, False])
def test_unlit_stage_gets_the_camera_light_unless_disabled(renderer_factory, camera_light):
    snap = lit_quad_stage(with_light=False)
    assert snap.lights == ()
    cam = ortho_camera([0.5, 0.5, 5.0], [0.5, 0.5, 0.0], aperture=(3.0, 3.0))
    frame = renderer_factory(width=SIZE, height=SIZE, camera_light=camera_light).render(snap, cam)
    rgb, alpha = frame["color"][..., :3], frame["color"][..., 3]
    centre = rgb[SIZE // 2 - 4:SIZE // 2 + 4, SIZE // 2 - 4:SIZE // 2 + 4]
    assert alpha[SIZE // 2, SIZE // 2] == 1.0                     # the quad is drawn either way
    if camera_light:
        # headlight irradiance π on a surface facing it: L = ρ/π · π = ρ
        assert np.allclose(centre, ALBEDO, atol=0.01)
    else:
        assert rgb.max() == 0.0


def test_authored_light_replaces_the_camera_light(renderer_factory):
    snap = lit_quad_stage(with_light=True)
    assert [light.prim_path for light in snap.lights] == ["/sun"]
    cam = ortho_camera([0.5, 0.5, 5.0], [0.5, 0.5, 0.0], aperture=(3.0, 3.0))
    frame = renderer_factory(width=SIZE, height=SIZE).render(snap, cam)
    assert frame["color"][..., :3].max() == 0.0                   # only the dark sun lights it
