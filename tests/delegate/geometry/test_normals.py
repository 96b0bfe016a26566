"""Newell normals, degenerate-face detection, smooth vertex normals."""

import numpy as np

from delegate.geometry.normals import (
    degenerate_faces,
    newell_normals,
    next_corners,
    smooth_vertex_normals,
)

CUBE_POINTS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
# outward CCW quads
CUBE_FACES = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]


def test_next_corners_wrap_per_face():
    assert next_corners(np.array([3, 4])).tolist() == [1, 2, 0, 4, 5, 6, 3]


def test_newell_normal_length_is_twice_the_area():
    n = newell_normals(CUBE_POINTS, [4] * 6, np.ravel(CUBE_FACES))
    assert np.allclose(np.linalg.norm(n, axis=1), 8.0)
    assert np.allclose(n[0] / 8, [-1, 0, 0]) and np.allclose(n[1] / 8, [1, 0, 0])


def test_smooth_cube_corner_normals_point_along_diagonals():
    n = smooth_vertex_normals(CUBE_POINTS, [4] * 6, np.ravel(CUBE_FACES))
    assert np.allclose(n, CUBE_POINTS / np.sqrt(3), atol=1e-12)


def test_degenerate_faces():
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1e6, 0, 0]], float)
    counts = np.array([3, 3, 2, 3])
    idx = [0, 1, 2, 0, 1, 3, 0, 1, 1, 1, 3]      # collinear, fine, 2-gon, repeated vertex
    assert degenerate_faces(pts, counts, idx).tolist() == [True, False, True, True]
