"""Measures of a triangle mesh the translucency terms decide with (GL-free).

* ``mean_chord``: Cauchy's formula 4V/S — the mean length of the lines of an isotropic
  (uniformly random) field through a convex body, and what a dome's light crosses on its
  way through a translucent prim (``glsl/include/dome.glsl``).
* ``mean_edge``, ``vertex_areas``, ``is_convex``: whether a mesh resolves the tsm glow at its
  vertices, each vertex's share of the surface (the glow splat's power), and whether any
  part of it faces another (``passes/tsm_vertex_glow.py``).
"""

from __future__ import annotations

import numpy as np

# below this volume-to-area³ᐟ² ratio the surface encloses (almost) nothing: no chord
MIN_COMPACTNESS = 1e-6
CONVEX_SAMPLES = 64           # vertices tested against every face plane
CONVEX_TOLERANCE = 1e-4       # × the mesh's extent: in front of a plane by more is concave
CONVEX_CHUNK = 8192           # faces per numpy block (memory)


def world_points(points, world_from_object=None) -> np.ndarray:
    p = np.asarray(points, np.float64)
    if world_from_object is None:
        return p
    m = np.asarray(world_from_object, np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def _corners(p: np.ndarray, triangles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    return p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]


def mean_chord(points, triangles, world_from_object=None) -> float:
    """4|V|/S of the triangle mesh (world units), or 0 where it encloses no volume."""
    a, b, c = _corners(world_points(points, world_from_object), triangles)
    if len(a) == 0:
        return 0.0
    cross = np.cross(b - a, c - a)
    area = 0.5 * float(np.linalg.norm(cross, axis=1).sum())
    volume = abs(float(np.einsum("ij,ij->i", a, cross).sum()) / 6.0)
    if not (area > 0.0) or volume < MIN_COMPACTNESS * area ** 1.5:
        return 0.0
    return 4.0 * volume / area


def mean_edge(points, triangles, world_from_object=None) -> float:
    """Mean triangle edge length in world units (∞ without triangles)."""
    a, b, c = _corners(world_points(points, world_from_object), triangles)
    if len(a) == 0:
        return np.inf
    return float(np.mean([np.linalg.norm(u - v, axis=1) for u, v in ((a, b), (b, c), (c, a))]))


def vertex_areas(points, triangles, world_from_object=None) -> np.ndarray:
    """Each vertex's share of the surface (a third of its triangles' areas), world units²."""
    p = world_points(points, world_from_object)
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    a, b, c = _corners(p, tri)
    third = np.linalg.norm(np.cross(b - a, c - a), axis=1) / 6.0
    out = np.zeros(len(p))
    for k in range(3):
        np.add.at(out, tri[:, k], third)
    return out


def is_convex(points, triangles) -> bool:
    """No sampled vertex lies in front of any face's plane (CONVEX_SAMPLES vertices spread
    over the index range, against every face). A dent no sampled vertex sits in can be
    missed: what it would bounce is as small as it is."""
    p = np.asarray(points, np.float64)
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    if len(tri) < 4:
        return True
    extent = float(np.max(np.ptp(p, axis=0))) or 1.0
    sample = p[np.linspace(0, len(p) - 1, min(CONVEX_SAMPLES, len(p))).astype(int)]
    for lo in range(0, len(tri), CONVEX_CHUNK):
        a, b, c = _corners(p, tri[lo:lo + CONVEX_CHUNK])
        n = np.cross(b - a, c - a)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        ahead = sample @ n.T - np.einsum("ij,ij->i", a, n)[None, :]
        if ahead.max() > CONVEX_TOLERANCE * extent:
            return False
    return True
