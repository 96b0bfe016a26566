"""A closed mesh's mean chord length: Cauchy's formula 4V/S — the mean length of the
lines of an isotropic (uniformly random) field through a convex body, and what a dome's
light crosses on its way through a translucent prim (``glsl/include/dome.glsl``)."""

from __future__ import annotations

import numpy as np

# below this volume-to-area³ᐟ² ratio the surface encloses (almost) nothing: no chord
MIN_COMPACTNESS = 1e-6


def mean_chord(points, triangles, world_from_object=None) -> float:
    """4|V|/S of the triangle mesh (world units), or 0 where it encloses no volume."""
    p = np.asarray(points, np.float64)
    if world_from_object is not None:
        m = np.asarray(world_from_object, np.float64)
        p = p @ m[:3, :3].T + m[:3, 3]
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return 0.0
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    cross = np.cross(b - a, c - a)
    area = 0.5 * float(np.linalg.norm(cross, axis=1).sum())
    volume = abs(float(np.einsum("ij,ij->i", a, cross).sum()) / 6.0)
    if not (area > 0.0) or volume < MIN_COMPACTNESS * area ** 1.5:
        return 0.0
    return 4.0 * volume / area
