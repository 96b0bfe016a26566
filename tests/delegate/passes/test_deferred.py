"""Deferred lighting (passes/deferred.py) gives the forward pass's pixels: same surface
evaluation, same light loop, once per sample instead of per triangle."""

import numpy as np
import pytest

from delegate.frame import AOVS
from delegate.snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from tests.delegate.render.snapshots import (
    distant_light,
    lambert,
    perspective_camera,
    point_light,
    quad,
    snapshot,
    sphere,
)

ALL_AOVS = tuple(AOVS)


def mixed_scene():
    """Opaque Lambert, a translucent prim, a specular prim, a blended pane in front, two
    lights (one local): every per-prim input the prim table carries differs."""
    jade = MaterialData("/Looks/jade", translucent=TranslucentData(
        sigma_s=(0.2, 0.25, 0.3), sigma_a=(0.001, 0.002, 0.005), mm_per_unit=1.0))
    shiny = MaterialData("/Looks/shiny", PreviewSurfaceData(diffuse_color=(0.2, 0.4, 0.6),
                                                            roughness=0.3, metallic=0.5))
    glass = MaterialData("/Looks/glass", PreviewSurfaceData(diffuse_color=(0.9, 0.2, 0.2),
                                                            opacity=0.4))
    meshes = [sphere("/World/lambert", radius=0.5, centre=(-0.8, 0, 0), material="/Looks/lambert"),
              sphere("/World/jade", radius=0.6, centre=(0.6, 0.2, -0.3), material="/Looks/jade"),
              sphere("/World/shiny", radius=0.4, centre=(0.0, -0.7, 0.2), material="/Looks/shiny"),
              quad("/World/pane", (0.3, 0.0, 1.2), 0.5, material="/Looks/glass")]
    lights = [distant_light([0.3, 0.5, 1.0], 2.0, path="/key"),
              point_light([-1.5, 1.5, 1.5], 4.0, path="/lamp")]
    return snapshot(meshes, lights, [lambert(albedo=0.6), jade, shiny, glass])


@pytest.mark.parametrize("samples", [1, 2])
def test_deferred_equals_forward(renderer_factory, samples):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    kw = {"width": 48, "height": 40, "pixel_samples": samples, "shadow_map_size": 256,
          "cube_face_size": 16}
    fwd = renderer_factory(shading="forward", **kw)
    dfr = renderer_factory(shading="deferred", **kw)
    a = fwd.render(mixed_scene(), cam, aovs=ALL_AOVS)
    b = dfr.render(mixed_scene(), cam, aovs=ALL_AOVS)
    assert fwd.forward.last_shading == "forward" and dfr.forward.last_shading == "deferred"
    assert set(np.unique(a["primId"])) == {-1.0, 0.0, 1.0, 2.0}    # the pane has no id
    assert a["translucency"].max() > 0.0
    for name in ALL_AOVS:
        np.testing.assert_allclose(b[name], a[name], rtol=1e-5, atol=1e-6, err_msg=name)
    np.testing.assert_array_equal(b["primId"], a["primId"])
