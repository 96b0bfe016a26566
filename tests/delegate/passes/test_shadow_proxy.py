"""Shadow casters over the budget draw their decimated proxy only into the shadow tiles
whose texel footprint hides the proxy's error, and the shadow changes little there."""

import numpy as np

from tests.delegate.render.snapshots import (
    distant_light,
    lambert,
    perspective_camera,
    quad,
    snapshot,
    sphere,
)


def scene():
    return snapshot([sphere("/World/ball", radius=0.6, centre=(0, 0.3, 0), subdivisions=5,
                            material="/Looks/lambert"),               # 20480 triangles
                     quad("/World/ground", (0, -0.5, 0), 2.0, normal_axis=1,
                          material="/Looks/lambert")],
                    [distant_light([0.3, 1.0, 0.4], 2.0)], [lambert(albedo=0.7)])


def test_proxy_where_the_footprint_allows_it(renderer_factory):
    cam = perspective_camera([0, 1.5, 4], [0, 0, 0], focal=3.0)
    kw = {"width": 64, "height": 64, "pixel_samples": 1, "shadow_proxy_triangles": 2000}
    coarse = renderer_factory(shadow_map_size=64, **kw)      # texel ≈ 0.05: proxy allowed
    fine = renderer_factory(shadow_map_size=4096, **kw)      # texel ≈ 0.0008: not allowed
    full = renderer_factory(shadow_map_size=64, **{**kw, "shadow_proxy_triangles": 0})
    a = coarse.render(scene(), cam)
    proxy = next(g for g in coarse.index.meshes.values() if g.prim_path == "/World/ball")
    error = proxy.ensure_proxy(coarse.param, 2000).error
    assert 0.0 < error < 0.01                                # r = 0.6, 2000 triangles
    assert a.stats["shadow_proxy_tiles"] == 1
    assert fine.render(scene(), cam).stats["shadow_proxy_tiles"] == 0
    b = full.render(scene(), cam)
    assert b.stats["shadow_proxy_tiles"] == 0
    diff = np.abs(a["color"] - b["color"])[..., :3]
    assert diff.mean() < 2e-3 and (diff.max(axis=2) > 0.05).mean() < 0.01
