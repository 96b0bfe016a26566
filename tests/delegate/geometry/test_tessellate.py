"""Implicit-shape tessellation against analytic area, volume and chord error."""

import numpy as np
import pytest

from delegate.geometry import tessellate as T


def area_volume(p, tris):
    c = np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]])
    return 0.5 * np.linalg.norm(c, axis=1).sum(), np.einsum("ij,ij->", p[tris[:, 0]], c) / 6


def outward(p, n, tris):
    c = np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]])
    return np.einsum("ij,ij->i", c, n[tris].mean(axis=1)).min() > 0


@pytest.mark.parametrize("name,shape,area,volume", [
    ("sphere", T.sphere(2.0), 16 * np.pi, 32 / 3 * np.pi),
    ("cylinder", T.cylinder(1.0, 3.0, "X"), 2 * np.pi * 3 + 2 * np.pi, 3 * np.pi),
    ("cone", T.cone(1.0, 2.0, "Y"), np.pi * np.sqrt(5) + np.pi, 2 * np.pi / 3),
    ("capsule", T.capsule(0.5, 2.0, "Z"), np.pi * 2 + np.pi, np.pi * 0.5 + np.pi / 6),
    ("cube", T.cube(3.0), 54.0, 27.0),
])
def test_area_and_volume_within_one_percent(name, shape, area, volume):
    p, n, tris, uv = shape
    a, v = area_volume(p, tris)
    assert abs(a / area - 1) < 0.01 and abs(v / volume - 1) < 0.01
    assert outward(p, n, tris)
    assert len(uv) == len(p)


def test_sphere_chord_error_below_half_percent():
    p, n, tris, _ = T.sphere(1.0)
    centroids = p[tris].mean(axis=1)
    assert 1 - np.linalg.norm(centroids, axis=1).min() < 0.005
    assert np.allclose(np.linalg.norm(n, axis=1), 1) and np.allclose(p, n)


def test_axes_and_plane_orientation():
    p, *_ = T.cylinder(0.5, 4.0, "Y")
    assert np.allclose(p.min(0), [-0.5, -2, -0.5]) and np.allclose(p.max(0), [0.5, 2, 0.5])
    for axis, normal, size in (("Z", [0, 0, 1], [2, 3, 0]), ("Y", [0, 1, 0], [2, 0, 3]),
                               ("X", [1, 0, 0], [0, 3, 2])):
        p, n, tris, _ = T.plane(2.0, 3.0, axis)
        assert np.allclose(n, normal) and np.allclose(p.max(0) - p.min(0), size)
        assert outward(p, n, tris)


def test_cube_faces_are_flat():
    p, n, _tris, _ = T.cube(1.0)
    assert np.allclose(np.abs(n).sum(axis=1), 1)
    assert np.allclose((p * n).sum(axis=1), 0.5)
