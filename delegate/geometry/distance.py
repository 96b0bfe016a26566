"""Point–triangle distances (GL-free, vectorised), for the decimated proxies' error."""

from __future__ import annotations

import numpy as np


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray,
                            c: np.ndarray) -> np.ndarray:
    """Distance from each point p[i] to triangle (a[i], b[i], c[i]); arrays (N, 3).

    The closest point by Voronoi region of the triangle (Ericson, Real-Time Collision
    Detection §5.1.5); degenerate triangles fall back to their closest edge."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    safe = np.where(np.abs(denom) > 1e-300, denom, 1.0)
    v, w = vb / safe, vc / safe
    closest = a + ab * v[:, None] + ac * w[:, None]          # inside the face
    edges = [(a, b), (b, c), (c, a)]
    on_edge = np.stack([_segment_closest(p, s, e) for s, e in edges])
    edge_d = np.linalg.norm(on_edge - p[None], axis=2)
    best_edge = on_edge[np.argmin(edge_d, axis=0), np.arange(len(p))]
    inside = (va >= 0) & (vb >= 0) & (vc >= 0) & (np.abs(denom) > 1e-300)
    closest = np.where(inside[:, None], closest, best_edge)
    return np.linalg.norm(p - closest, axis=1)


def _segment_closest(p, s, e):
    d = e - s
    t = np.clip(_dot(p - s, d) / np.maximum(_dot(d, d), 1e-300), 0.0, 1.0)
    return s + d * t[:, None]


def _dot(x, y):
    return np.einsum("ij,ij->i", x, y)
