"""The seed's SH bands redone per light: moving one of three lights redraws its shadow
tile, its accumulation band and its SH band only, and the frame equals a fresh render."""

import numpy as np

from delegate.render.renderer import Renderer
from delegate.settings import RenderSettings
from delegate.snapshot import MaterialData, TranslucentData
from tests.delegate.render.snapshots import (
    distant_light,
    perspective_camera,
    point_light,
    snapshot,
    sphere,
)


def scene(key_direction):
    jade = MaterialData("/Looks/jade", translucent=TranslucentData(
        sigma_s=(0.2, 0.25, 0.3), sigma_a=(0.001, 0.002, 0.005), mm_per_unit=1.0))
    lights = [distant_light(key_direction, 2.0, path="/key"),
              distant_light([0.0, 0.3, -1.0], 1.5, path="/back"),
              point_light([1.5, 2.0, 1.0], 3.0, path="/lamp")]
    return snapshot([sphere("/World/s", radius=0.8, material="/Looks/jade")], lights, [jade])


def sh_of(r):
    return r.sh_bands.read("/World/s", 3)


def test_moving_one_light_redoes_only_its_passes(ctx):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    settings = RenderSettings(width=48, height=48, shadow_map_size=128, cube_face_size=16,
                              quality="final", translucency_model="banterle")
    warm = Renderer(settings, ctx=ctx)
    try:
        warm.render(scene([0.3, 0.5, 1.0]), cam, aovs=("color", "translucency"))
        moved = scene([0.5, 0.5, 0.8])
        frame = warm.render(moved, cam, aovs=("color", "translucency"))
        assert frame.stats["passes"]["shadow"] == 1          # one draw, one tile of seven
        assert frame.stats["passes"]["accumulate"] == 1      # one band of three
        assert frame.stats["passes"]["sh_project"] == 1
        with Renderer(settings, ctx=ctx) as fresh:
            expected = fresh.render(moved, cam, aovs=("color", "translucency"))
            np.testing.assert_allclose(sh_of(warm), sh_of(fresh), rtol=1e-6, atol=1e-9)
        for name in ("color", "translucency"):
            np.testing.assert_allclose(frame[name], expected[name], rtol=1e-6, atol=1e-7)
        assert frame["translucency"].max() > 0.0
        again = warm.render(moved, cam)                      # nothing changed: nothing redone
        assert set(again.stats["passes"]) == {"forward", "resolve", "readback"}
    finally:
        warm.close()
