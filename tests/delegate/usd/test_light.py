"""UsdLux unit conventions (formulas in delegate/usd/light.py)."""

import math

import numpy as np
import pytest
from pxr import UsdLux

from tests.conftest import require_module

from .usd_helpers import snapshot


def light_of(stage, path):
    return next(light for light in snapshot(stage, strict=True).lights
                if light.prim_path == path)


def test_distant_light_irradiance(stage):
    d = UsdLux.DistantLight.Define(stage, "/sun")
    d.CreateIntensityAttr(2.0), d.CreateExposureAttr(1.0), d.CreateColorAttr((1, 0.5, 0.25))
    d.CreateAngleAttr(1.0)
    n = UsdLux.DistantLight.Define(stage, "/norm")
    n.CreateIntensityAttr(3.0), n.CreateNormalizeAttr(True)
    sun = light_of(stage, "/sun")
    solid = math.pi * math.sin(math.radians(0.5)) ** 2
    assert sun.irradiance == pytest.approx((4 * solid, 2 * solid, solid))
    assert sun.radiance == pytest.approx((4, 2, 1)) and np.allclose(sun.to_light, [0, 0, 1])
    norm = light_of(stage, "/norm")
    assert norm.irradiance == pytest.approx((3, 3, 3))
    assert norm.radiance[0] == pytest.approx(3 / (math.pi * math.sin(math.radians(0.53 / 2)) ** 2))


def test_sphere_light_intensity(stage):
    p = UsdLux.SphereLight.Define(stage, "/point")
    p.CreateRadiusAttr(0.0), p.CreateIntensityAttr(5.0)
    s = UsdLux.SphereLight.Define(stage, "/ball")
    s.CreateRadiusAttr(2.0), s.CreateIntensityAttr(5.0)
    sn = UsdLux.SphereLight.Define(stage, "/ball_norm")
    sn.CreateRadiusAttr(2.0), sn.CreateIntensityAttr(5.0), sn.CreateNormalizeAttr(True)
    assert light_of(stage, "/point").intensity == pytest.approx((5, 5, 5))
    assert light_of(stage, "/ball").intensity[1] == pytest.approx(5 * math.pi * 4)
    # normalized: L = 5 / (4π r²), J = L·π r² = 5/4 whatever the radius
    assert light_of(stage, "/ball_norm").intensity[2] == pytest.approx(1.25)


def test_rect_and_disk_lights(stage):
    r = UsdLux.RectLight.Define(stage, "/rect")
    r.CreateWidthAttr(2.0), r.CreateHeightAttr(3.0), r.CreateIntensityAttr(4.0)
    rn = UsdLux.RectLight.Define(stage, "/rect_norm")
    rn.CreateWidthAttr(2.0), rn.CreateHeightAttr(3.0), rn.CreateIntensityAttr(4.0)
    rn.CreateNormalizeAttr(True)
    d = UsdLux.DiskLight.Define(stage, "/disk")
    d.CreateRadiusAttr(0.5), d.CreateIntensityAttr(2.0)
    assert light_of(stage, "/rect").intensity[0] == pytest.approx(24.0)
    rect_norm = light_of(stage, "/rect_norm")
    assert rect_norm.intensity[0] == pytest.approx(4.0) and rect_norm.radiance[0] == pytest.approx(4 / 6)
    assert rect_norm.normalize and not light_of(stage, "/rect").normalize
    assert light_of(stage, "/disk").intensity[0] == pytest.approx(2 * math.pi * 0.25)


def test_spot_shaping_shadow_and_multipliers(stage):
    s = UsdLux.SphereLight.Define(stage, "/spot")
    shaping = UsdLux.ShapingAPI.Apply(s.GetPrim())
    shaping.CreateShapingConeAngleAttr(30.0), shaping.CreateShapingConeSoftnessAttr(0.2)
    UsdLux.ShadowAPI.Apply(s.GetPrim()).CreateShadowEnableAttr(False)
    s.CreateDiffuseAttr(0.5), s.CreateSpecularAttr(0.0)
    spot = light_of(stage, "/spot")
    assert spot.is_spot and spot.cone_angle == 30.0 and spot.cone_softness == pytest.approx(0.2)
    assert not spot.shadow and spot.diffuse == 0.5 and spot.specular == 0.0
    UsdLux.SphereLight.Define(stage, "/bulb")
    assert not light_of(stage, "/bulb").is_spot and light_of(stage, "/bulb").shadow


def test_dome_light_colour_and_missing_texture(stage):
    dome = UsdLux.DomeLight.Define(stage, "/dome")
    dome.CreateColorAttr((0.5, 0.25, 1.0)), dome.CreateIntensityAttr(2.0)
    assert light_of(stage, "/dome").radiance == pytest.approx((1.0, 0.5, 2.0))
    dome.CreateTextureFileAttr("/nonexistent/sky.exr")
    snap = snapshot(stage)
    assert snap.lights[0].radiance == pytest.approx((1.0, 0.5, 2.0))
    assert len(snap.warnings) == 1 and "/dome" in snap.warnings[0]


def test_dome_texture_average(stage, tmp_path):
    oiio = require_module("OpenImageIO")
    path = str(tmp_path / "sky.exr")
    pixels = np.ones((8, 16, 3), np.float32) * [0.5, 1.0, 2.0]
    out = oiio.ImageOutput.create(path)
    out.open(path, oiio.ImageSpec(16, 8, 3, oiio.FLOAT))
    out.write_image(pixels)
    out.close()
    dome = UsdLux.DomeLight.Define(stage, "/dome")
    dome.CreateTextureFileAttr(path)
    assert light_of(stage, "/dome").radiance == pytest.approx((0.5, 1.0, 2.0), rel=1e-5)
