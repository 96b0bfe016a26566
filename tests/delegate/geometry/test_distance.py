"""point_triangle_distance against a dense sampling of each triangle."""

import numpy as np

from delegate.geometry.distance import point_triangle_distance


def test_matches_brute_force_over_random_triangles():
    rng = np.random.default_rng(3)
    n = 200
    a, b, c, p = (rng.normal(size=(n, 3)) for _ in range(4))
    got = point_triangle_distance(p, a, b, c)
    u, v = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201))
    keep = (u + v) <= 1.0
    u, v = u[keep], v[keep]
    for i in range(n):
        pts = a[i] + np.outer(u, b[i] - a[i]) + np.outer(v, c[i] - a[i])
        brute = np.linalg.norm(pts - p[i], axis=1).min()
        assert got[i] <= brute + 1e-9                    # never above a sampled point
        assert got[i] >= brute - 0.02 * np.linalg.norm(b[i] - a[i]) - 0.02 * np.linalg.norm(c[i] - a[i])


def test_analytic_cases():
    a, b, c = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    above = point_triangle_distance(np.array([[0.2, 0.2, 3.0]]), a, b, c)
    corner = point_triangle_distance(np.array([[-3.0, -4.0, 0.0]]), a, b, c)
    edge = point_triangle_distance(np.array([[1.0, 1.0, 0.0]]), a, b, c)
    np.testing.assert_allclose([above[0], corner[0], edge[0]], [3.0, 5.0, np.sqrt(0.5)])
