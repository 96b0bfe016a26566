"""The shipped analytic scenes through the whole pipeline (USD units → pixels)."""

from pathlib import Path

import numpy as np
import pytest

import delegate as hdjade
from delegate.errors import GLContextError
from delegate.geometry.camera_math import camera_from_world, clip_from_camera
from delegate.usd.camera import find_camera
from delegate.usd.stage import open_stage

SCENES = Path(__file__).resolve().parents[3] / "scenes"
SIZE = 64
RHO = 0.5


def analytic_sphere_hits(camera, size):
    """World hit points and normals of the unit sphere at the origin, per pixel centre."""
    inv = np.linalg.inv(clip_from_camera(camera, 1.0) @ camera_from_world(camera))
    ys, xs = np.mgrid[0:size, 0:size] + 0.5
    ndc = np.stack([xs / size * 2 - 1, 1 - ys / size * 2], -1)
    def at(z):
        p = np.concatenate([ndc, np.full((size, size, 1), z), np.ones((size, size, 1))], -1) @ inv.T
        return p[..., :3] / p[..., 3:]
    o, d = at(-1.0), at(1.0) - at(-1.0)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = np.sum(o * d, -1)
    disc = b * b - (np.sum(o * o, -1) - 1.0)
    hit = o + (-b - np.sqrt(np.maximum(disc, 0)))[..., None] * d
    return hit, disc > 0


def interior(mask, px=2):
    m = mask.copy()
    for _ in range(px):
        m[1:-1, 1:-1] &= m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
        m[[0, -1]] = m[:, [0, -1]] = False
    return m


@pytest.mark.parametrize("scene", ["lambert_sphere", "lambert_sphere_point"])
def test_shipped_lambert_scene_matches_analytic_value(ctx, scene):
    path = SCENES / f"{scene}.usda"
    stage = open_stage(str(path))
    with hdjade.StageRenderer(stage, ctx=ctx, width=SIZE, shadow_map_size=1024) as r:
        frame = r.render(0.0)
        camera = find_camera(stage, None, r.settings, 0.0)
    hit, mask = analytic_sphere_hits(camera, SIZE)
    n = hit
    if scene == "lambert_sphere":   # normalized DistantLight: E = intensity = 2
        to_light = np.array([0.4, 0.5, 1.0]) / np.linalg.norm([0.4, 0.5, 1.0])
        expected = RHO / np.pi * 2.0 * np.maximum(np.sum(n * to_light, -1), 0)
    else:                           # treatAsPoint SphereLight: J = intensity = 20 W/sr
        v = np.array([2.0, 2.0, 2.8]) - hit
        r2 = np.sum(v * v, -1)
        expected = RHO / np.pi * 20.0 * np.maximum(np.sum(n * v, -1), 0) / r2 ** 1.5
    inside = interior(mask)
    got = frame["color"][..., 0]
    # 1% of the peak everywhere off the silhouette band (the faceted terminator may
    # self-shadow where cos θ → 0), and 1% relative wherever the surface is well lit
    assert np.max(np.abs(got - expected)[inside]) < 0.01 * expected.max()
    lit = inside & (expected > 0.2 * expected.max())
    assert np.max(np.abs(got - expected)[lit] / expected[lit]) < 0.01
    assert lit.sum() > 300


def test_missing_egl_is_one_clear_message(monkeypatch):
    import moderngl

    from delegate.gl.context import create_context
    def fail(**kwargs):
        raise Exception("eglGetDisplay failed")  # noqa: TRY002 (what moderngl raises)
    monkeypatch.setattr(moderngl, "create_context", fail)
    with pytest.raises(GLContextError, match="apt-get install libegl1 libegl-mesa0"):
        create_context()
