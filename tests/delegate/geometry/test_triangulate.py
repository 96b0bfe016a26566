"""Triangulation: exact area partition and counter-clockwise triangles for concave n-gons."""

import numpy as np
import pytest

from delegate.geometry.normals import newell_normals
from delegate.geometry.triangulate import ear_clip, triangulate


def shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def star(points=5, inner=0.4):
    ang = np.pi * 2 * np.arange(2 * points) / (2 * points)
    r = np.where(np.arange(2 * points) % 2 == 0, 1.0, inner)
    return np.stack([r * np.cos(ang), r * np.sin(ang)], 1)


L_HEXAGON = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
COMB = np.array([[0, 0], [5, 0], [5, 3], [4, 3], [4, 1], [3, 1], [3, 3], [2, 3], [2, 1],
                 [1, 1], [1, 3], [0, 3]], float)


def tilt(xy, seed=0):
    """Embed a 2D polygon in 3D on a random plane (rotation + offset)."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return np.c_[xy, np.zeros(len(xy))] @ q.T + [3.0, -2.0, 7.0]


def tri_area_vectors(p, tris):
    return 0.5 * np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]])


@pytest.mark.parametrize("poly", [L_HEXAGON, star(), star(7, 0.2), COMB], ids=["L", "star5", "star7", "comb"])
def test_concave_area_and_winding(poly):
    p3 = tilt(poly)
    tris = ear_clip(p3)
    assert len(tris) == len(poly) - 2
    normal = newell_normals(p3, [len(p3)], np.arange(len(p3)))[0]
    normal /= np.linalg.norm(normal)
    signed = tri_area_vectors(p3, tris) @ normal
    assert signed.min() > 0                                  # every triangle CCW about n
    assert abs(signed.sum() - shoelace(poly)) < 1e-9


def test_clockwise_input_gives_triangles_ccw_about_its_own_normal():
    p3 = tilt(L_HEXAGON[::-1].copy(), seed=3)
    tris = ear_clip(p3)
    normal = newell_normals(p3, [6], np.arange(6))[0]
    signed = tri_area_vectors(p3, tris) @ (normal / np.linalg.norm(normal))
    assert signed.min() > 0 and abs(signed.sum() - 3.0) < 1e-9


def test_collinear_vertex_is_dropped_without_area_loss():
    square = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2]], float)
    tris = ear_clip(tilt(square))
    area = np.linalg.norm(tri_area_vectors(tilt(square), tris), axis=1)
    assert abs(area.sum() - 4.0) < 1e-9 and area.min() > 1e-9


def test_mixed_faces_keep_face_ids_and_concave_quad():
    # a triangle, a concave "dart" quad (reflex at corner 3), and the L hexagon
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0],
                       [0, 0, 1], [2, 0, 1], [0, 2, 1], [0.5, 0.5, 1]] +
                      [[x, y, 2] for x, y in L_HEXAGON], float)
    counts = [3, 4, 6]
    indices = [0, 1, 2, 3, 4, 5, 6] + list(range(7, 13))
    tris, faces = triangulate(points, counts, indices)
    assert faces.tolist() == [0, 1, 1, 2, 2, 2, 2]
    p = points[np.asarray(indices)[tris]]
    z_area = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert z_area.min() > 0
    dart = shoelace(points[3:7, :2])                           # 1.5, reflex at (0.5, 0.5)
    assert abs(z_area[faces == 1].sum() - dart) < 1e-12
    assert abs(z_area[faces == 2].sum() - 3.0) < 1e-12
