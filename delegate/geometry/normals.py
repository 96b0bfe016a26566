"""Polygon normals for meshes given as USD topology (face counts + face-vertex indices).

All functions take ``points`` (V,3), ``counts`` (F,) with every count >= 3 and
``indices`` (sum(counts),) into ``points``; none of them read pxr. Normals follow the
authored winding (counter-clockwise = front, the right-hand rule); callers flip the sign
for leftHanded meshes.
"""

from __future__ import annotations

import numpy as np


def corner_faces(counts: np.ndarray) -> np.ndarray:
    """Face index of every face-vertex corner, (sum(counts),) int64."""
    return np.repeat(np.arange(len(counts)), counts)


def next_corners(counts: np.ndarray) -> np.ndarray:
    """For every corner, the index of the next corner around its face (wrapping)."""
    counts = np.asarray(counts, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    face = corner_faces(counts)
    local = np.arange(int(counts.sum())) - offsets[face]
    return offsets[face] + (local + 1) % counts[face]


def newell_normals(points, counts, indices) -> np.ndarray:
    """Unnormalised Newell normal per face, (F,3) float64: its length is twice the area
    of the polygon (exact for planar polygons, a best-fit plane normal otherwise)."""
    counts = np.asarray(counts, dtype=np.int64)
    if len(counts) == 0:
        return np.zeros((0, 3))
    if counts.min() == 3 == counts.max():  # all triangles: (p1 − p0) × (p2 − p0) is the same
        t = np.asarray(points, dtype=np.float64)[np.asarray(indices, dtype=np.int64).reshape(-1, 3)]
        return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    p = np.asarray(points, dtype=np.float64)[np.asarray(indices, dtype=np.int64)]
    offsets = np.cumsum(counts) - counts
    centroid = np.add.reduceat(p, offsets, axis=0) / counts[:, None]
    p = p - centroid[corner_faces(counts)]     # centring keeps large coordinates exact
    cross = np.cross(p, p[next_corners(counts)])
    return np.add.reduceat(cross, offsets, axis=0)


def degenerate_faces(points, counts, indices, rel_eps: float = 1e-10) -> np.ndarray:
    """Boolean (F,) mask of faces with fewer than 3 corners or (near-)zero area.

    A face is degenerate when |2·area| <= rel_eps · Σ|edge|² (scale-invariant)."""
    counts = np.asarray(counts, dtype=np.int64)
    if len(counts) and counts.min() == 3 == counts.max():  # all triangles: no regrouping
        t = np.asarray(points, dtype=np.float64)[np.asarray(indices, dtype=np.int64).reshape(-1, 3)]
        e0, e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 1], t[:, 0] - t[:, 2]
        edge2 = (e0 * e0).sum(1) + (e1 * e1).sum(1) + (e2 * e2).sum(1)
        return np.linalg.norm(np.cross(e0, -e2), axis=1) <= rel_eps * edge2
    bad = counts < 3
    good = ~bad
    if not good.any():
        return bad
    cnt, idx = _subset(counts, indices, good)
    p = np.asarray(points, dtype=np.float64)[idx]
    edges = p[next_corners(cnt)] - p
    offsets = np.cumsum(cnt) - cnt
    edge2 = np.add.reduceat((edges ** 2).sum(axis=1), offsets)
    area2 = np.linalg.norm(newell_normals(points, cnt, idx), axis=1)
    bad[np.flatnonzero(good)] = area2 <= rel_eps * edge2
    return bad


def _subset(counts, indices, keep_faces):
    face = corner_faces(counts)
    return counts[keep_faces], np.asarray(indices)[keep_faces[face]]


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; zero rows stay zero."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def smooth_vertex_normals(points, counts, indices, face_normals=None) -> np.ndarray:
    """Area-weighted smooth normal per point, (V,3) unit vectors (zero for unused points).

    Each face adds its Newell normal (length 2·area) to each of its vertices, so the
    weighting does not depend on how the face is later triangulated."""
    if face_normals is None:
        face_normals = newell_normals(points, counts, indices)
    acc = np.zeros((len(points), 3))
    np.add.at(acc, np.asarray(indices, dtype=np.int64),
              np.asarray(face_normals)[corner_faces(np.asarray(counts))])
    return normalize(acc)
