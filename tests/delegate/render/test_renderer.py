"""Renderer on hand-built snapshots: analytic Lambert values, pixel placement, shadows."""

import numpy as np
import pytest

from delegate.geometry.camera_math import project_points

from .snapshots import (
    distant_light,
    lambert,
    ortho_camera,
    perspective_camera,
    point_light,
    quad,
    snapshot,
    sphere,
)

SIZE = 96


def sphere_normals_per_pixel(camera, width, height, radius=1.0):
    """Analytic ray-cast of a sphere at the origin: unit normals and distance to the silhouette."""
    from delegate.geometry.camera_math import camera_from_world, clip_from_camera
    inv = np.linalg.inv(clip_from_camera(camera, width / height) @ camera_from_world(camera))
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    ndc = np.stack([xs / width * 2 - 1, 1 - ys / height * 2], axis=-1)
    def unproject(z):
        p = np.concatenate([ndc, np.full(ndc.shape[:2] + (1,), z), np.ones(ndc.shape[:2] + (1,))], -1)
        w = p @ inv.T
        return w[..., :3] / w[..., 3:]
    o, far = unproject(-1.0), unproject(1.0)
    d = far - o
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = np.sum(o * d, -1)
    c = np.sum(o * o, -1) - radius ** 2
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0))
    hit = o + t[..., None] * d
    n = hit / radius
    # distance of the ray to the centre vs radius → pixel distance to the silhouette
    miss = np.sqrt(np.maximum(np.sum(o * o, -1) - b * b, 0))
    return n, disc > 0, miss


def silhouette_band_mask(hit, px=2):
    """Pixels at least ``px`` pixels inside the hit region."""
    inside = hit.copy()
    for _ in range(px):
        inside[1:-1, 1:-1] &= inside[:-2, 1:-1] & inside[2:, 1:-1] & inside[1:-1, :-2] & inside[1:-1, 2:]
        inside[[0, -1], :] = False
        inside[:, [0, -1]] = False
    return inside


@pytest.mark.parametrize("camera_kind", ["perspective", "orthographic"])
def test_lambert_sphere_under_distant_light(renderer_factory, camera_kind):
    rho, e = 0.5, 2.0
    to_light = np.array([0.4, 0.5, 1.0])
    to_light /= np.linalg.norm(to_light)
    cam = perspective_camera([0, 0, 6], [0, 0, 0], focal=5.0) if camera_kind == "perspective" \
        else ortho_camera([0, 0, 6], [0, 0, 0], aperture=(2.6, 2.6))
    snap = snapshot([sphere(material="/Looks/lambert")], [distant_light(to_light, e)],
                    [lambert(albedo=rho)])
    frame = renderer_factory(width=SIZE, shadow_map_size=1024).render(snap, cam)
    n, hit, _ = sphere_normals_per_pixel(cam, SIZE, SIZE)
    expected = rho / np.pi * e * np.maximum(np.sum(n * to_light, -1), 0)
    inside = silhouette_band_mask(hit, 2)
    got = frame["color"][..., 0]
    err = np.abs(got - expected)[inside]
    # 1% of the peak value everywhere inside, and 1% relative where the surface is well lit
    assert err.max() <= 0.01 * rho / np.pi * e
    lit = inside & (expected > 0.2 * rho / np.pi * e)
    assert np.max(np.abs(got - expected)[lit] / expected[lit]) <= 0.01
    assert frame["color"][..., 3][silhouette_band_mask(~hit, 1)].max() == 0.0  # 1 px outside: empty
    assert frame["color"][..., 3][inside].min() == 1.0


def test_point_light_inverse_square_on_plane(renderer_factory):
    h, j, rho = 1.5, 4.0, 0.8
    cam = ortho_camera([0, 0, 5], [0, 0, 0], aperture=(4.0, 4.0))
    snap = snapshot([quad("/World/ground", [0, 0, 0], 2.0, material="/Looks/lambert")],
                    [point_light([0.3, -0.2, h], j)], [lambert(albedo=rho)])
    frame = renderer_factory(width=64, shadow_map_size=512).render(snap, cam)
    ys, xs = np.mgrid[0:64, 0:64] + 0.5
    wx, wy = xs / 64 * 4 - 2, 2 - ys / 64 * 4
    r2 = (wx - 0.3) ** 2 + (wy + 0.2) ** 2 + h * h
    expected = rho / np.pi * j * (h / np.sqrt(r2)) / r2
    got = frame["color"][..., 0]
    np.testing.assert_allclose(got[2:-2, 2:-2], expected[2:-2, 2:-2], rtol=0.01)


@pytest.mark.parametrize("kind,offsets", [("perspective", (0.0, 0.0)), ("perspective", (0.3, -0.2)),
                                           ("orthographic", (0.0, 0.0)), ("orthographic", (0.4, 0.25))])
def test_world_point_lands_on_predicted_pixel(renderer_factory, kind, offsets):
    w, h = 80, 60
    make = perspective_camera if kind == "perspective" else ortho_camera
    kw = {"focal": 4.0} if kind == "perspective" else {}
    cam = make([0.2, 0.1, 8], [0, 0, 0], aperture=(3.2, 2.4), offsets=offsets, **kw)
    points = np.array([[0.3, 0.2, 0.5], [-0.6, -0.3, -1.0]])
    for p in points:
        marker = quad("/World/marker", p, 0.04)
        frame = renderer_factory(width=w, pixel_samples=4).render(snapshot([marker], []), cam)
        alpha = frame["color"][..., 3]
        ys, xs = np.mgrid[0:h, 0:w] + 0.5
        centroid = np.array([np.sum(xs * alpha), np.sum(ys * alpha)]) / alpha.sum()
        predicted = project_points(p[None], cam, w, h)[0]
        assert np.linalg.norm(centroid - predicted) < 0.5


def test_quad_occluder_shadow_lands_where_geometry_says(renderer_factory):
    to_light = np.array([0.3, 0.0, 1.0])
    to_light /= np.linalg.norm(to_light)
    cam = ortho_camera([0, 0, 5], [0, 0, 0], aperture=(4.0, 4.0))
    occ_height, occ_half = 1.0, 0.5
    snap = snapshot([quad("/World/ground", [0, 0, 0], 2.0, material="/Looks/l"),
                     quad("/World/occluder", [0, 0, occ_height], occ_half, material="/Looks/l")],
                    [distant_light(to_light, 3.0)], [lambert("/Looks/l", 0.5)])
    frame = renderer_factory(width=80, shadow_map_size=1024).render(snap, cam, aovs=("color", "primId"))
    prim = frame["primId"][..., 0]
    ground_id = prim[2, 2]
    ys, xs = np.mgrid[0:80, 0:80] + 0.5
    wx, wy = xs / 80 * 4 - 2, 2 - ys / 80 * 4
    shift = occ_height * to_light[0] / to_light[2]  # shadow offset on the ground along -x
    sx, sy = wx + shift, wy                          # ground point → occluder-plane coords
    texel = 4.0 / 80
    inside = (np.abs(sx) < occ_half - 2 * texel) & (np.abs(sy) < occ_half - 2 * texel)
    outside = (np.abs(sx) > occ_half + 2 * texel) | (np.abs(sy) > occ_half + 2 * texel)
    ground = prim == ground_id
    lit_value = 0.5 / np.pi * 3.0 * to_light[2]
    color = frame["color"][..., 0]
    assert np.all(color[ground & inside] < 0.02 * lit_value)
    np.testing.assert_allclose(color[ground & outside], lit_value, rtol=0.01)
    assert np.count_nonzero(ground & inside) > 50
