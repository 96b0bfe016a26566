"""Triangulation of USD polygons (any vertex count, concave allowed).

Triangles are returned as *corner* indices (positions in the face-vertex list), so that
callers can index face-varying data and points alike. Every triangle winds
counter-clockwise about its face's Newell normal, i.e. it keeps the authored winding.
Quads are split vectorised along the diagonal through a reflex corner, convex larger
polygons are fanned (vectorised), concave ones ear-clipped after projection onto their
best-fit plane. No pxr in here.
"""

from __future__ import annotations

import numpy as np

from .normals import newell_normals

# Relative tolerance for "is this corner convex / inside the ear" tests, in units of
# the polygon's squared size (dimensionless).
_REL_EPS = 1e-12


def triangulate(points, counts, indices) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate faces (every count >= 3).

    Returns ``(tris, face_ids)``: ``tris`` (T,3) int64 corner indices and ``face_ids``
    (T,) int64, the face each triangle belongs to (0-based position in ``counts``)."""
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    points = np.asarray(points, dtype=np.float64)
    offsets = np.cumsum(counts) - counts
    parts = [_triangles(offsets, counts), _quads(points, indices, offsets, counts)]
    large = np.flatnonzero(counts > 4)
    convex = _convex(points, indices, offsets, counts, large)
    parts.append(_fans(offsets, counts, large[convex]))
    for face in large[~convex]:
        corners = np.arange(offsets[face], offsets[face] + counts[face])
        tris = ear_clip(points[indices[corners]])
        parts.append((corners[tris], np.full(len(tris), face)))
    tris = np.concatenate([p[0] for p in parts]).reshape(-1, 3)
    faces = np.concatenate([p[1] for p in parts])
    order = np.argsort(faces, kind="stable")     # keep triangles in face order
    return tris[order], faces[order]


def _triangles(offsets, counts):
    face = np.flatnonzero(counts == 3)
    o = offsets[face]
    return np.stack([o, o + 1, o + 2], axis=1), face


def _quads(points, indices, offsets, counts):
    face = np.flatnonzero(counts == 4)
    if len(face) == 0:
        return np.zeros((0, 3), np.int64), face
    c = offsets[face][:, None] + np.arange(4)            # (Q,4) corners
    p = points[indices[c]]                                # (Q,4,3)
    n = newell_normals(points, np.full(len(face), 4), indices[c].ravel())
    turn = np.cross(p - np.roll(p, 1, axis=1), np.roll(p, -1, axis=1) - p)
    reflex = np.einsum("qkj,qj->qk", turn, n) < 0.0
    split13 = reflex[:, 1] | reflex[:, 3]                 # diagonal through the reflex corner
    a = np.where(split13[:, None], c[:, [1, 2, 3]], c[:, [0, 1, 2]])
    b = np.where(split13[:, None], c[:, [1, 3, 0]], c[:, [0, 2, 3]])
    return np.concatenate([a, b]), np.concatenate([face, face])


def _convex(points, indices, offsets, counts, faces) -> np.ndarray:
    """Mask of ``faces`` whose every corner turns left about the Newell normal."""
    if len(faces) == 0:
        return np.zeros(0, bool)
    cnt = counts[faces]
    local = np.arange(len(cnt)).repeat(cnt)
    start = np.cumsum(cnt) - cnt
    pos = np.arange(int(cnt.sum())) - start[local]
    corners = offsets[faces][local] + pos
    prev = corners[start[local] + (pos - 1) % cnt[local]]
    nxt = corners[start[local] + (pos + 1) % cnt[local]]
    p, a, b = (points[indices[c]] for c in (corners, prev, nxt))
    n = newell_normals(points, cnt, indices[corners])
    size2 = np.einsum("ij,ij->i", n, n)[local] ** 0.5
    turn = np.einsum("ij,ij->i", np.cross(p - a, b - p), n[local])
    left = turn > _REL_EPS * 1e3 * size2 * np.linalg.norm(b - a, axis=1) ** 2
    return np.logical_and.reduceat(left, start)


def _fans(offsets, counts, faces):
    if len(faces) == 0:
        return np.zeros((0, 3), np.int64), faces
    cnt = counts[faces] - 2
    face = faces.repeat(cnt)
    k = np.arange(int(cnt.sum())) - (np.cumsum(cnt) - cnt).repeat(cnt)
    o = offsets[face]
    return np.stack([o, o + k + 1, o + k + 2], 1), face


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """(2,3) orthonormal axes (u, v) with u × v = normal/|normal|."""
    n = normal / np.linalg.norm(normal)
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(helper, n)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(n, u)])


def ear_clip(poly: np.ndarray) -> np.ndarray:
    """Ear-clip one polygon given as (n,3) points in winding order.

    Returns (n-2 or fewer, 3) local vertex indices, each triangle counter-clockwise about
    the polygon's Newell normal. Collinear (zero-area) vertices are dropped without a
    triangle; a self-intersecting polygon that has no ear falls back to a fan."""
    poly = np.asarray(poly, dtype=np.float64)
    n = len(poly)
    normal = newell_normals(poly, [n], np.arange(n))[0]
    if not np.any(normal):
        return np.zeros((0, 3), np.int64)
    xy = (poly - poly.mean(axis=0)) @ plane_basis(normal).T
    eps = _REL_EPS * float(np.ptp(xy, axis=0).max()) ** 2
    remaining = list(range(n))
    out = []
    while len(remaining) > 3:
        ear = _find_ear(xy, remaining, eps)
        if ear is None:
            break
        k, emit = ear
        m = len(remaining)
        if emit:
            out.append((remaining[k - 1], remaining[k], remaining[(k + 1) % m]))
        remaining.pop(k)
    if len(remaining) == 3:
        if _cross2(xy, *remaining) > eps:
            out.append(tuple(remaining))
    elif len(remaining) > 3:                               # no ear: fan the rest
        out += [(remaining[0], remaining[i], remaining[i + 1])
                for i in range(1, len(remaining) - 1)]
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def _cross2(xy, a, b, c) -> float:
    d1, d2 = xy[b] - xy[a], xy[c] - xy[b]
    return float(d1[0] * d2[1] - d1[1] * d2[0])


def _find_ear(xy, remaining, eps):
    """(position in ``remaining``, emit?) of the next vertex to clip, or None."""
    m = len(remaining)
    rem = np.asarray(remaining)
    for k in range(m):
        a, b, c = remaining[k - 1], remaining[k], remaining[(k + 1) % m]
        turn = _cross2(xy, a, b, c)
        if abs(turn) <= eps and not _is_spike(xy, a, b, c):
            return k, False                                # collinear: drop, no area
        if turn > eps and not _any_inside(xy, rem, a, b, c, eps):
            return k, True
    return None


def _is_spike(xy, a, b, c) -> bool:
    """Collinear corner where the boundary doubles back (b beyond the a-c segment)."""
    return float(np.dot(xy[b] - xy[a], xy[c] - xy[b])) < 0.0


def _any_inside(xy, rem, a, b, c, eps) -> bool:
    others = rem[(rem != a) & (rem != b) & (rem != c)]
    if len(others) == 0:
        return False
    p = xy[others]
    tri = xy[[a, b, c]]
    same = np.all(np.isclose(p[:, None, :], tri[None], atol=0, rtol=0), axis=2).any(axis=1)
    p = p[~same]                                           # repeated vertices don't block
    d = [_edge(tri[i], tri[(i + 1) % 3], p) for i in range(3)]
    return bool(np.any((d[0] >= -eps) & (d[1] >= -eps) & (d[2] >= -eps)))


def _edge(p0, p1, p):
    e = p1 - p0
    return e[0] * (p[:, 1] - p0[1]) - e[1] * (p[:, 0] - p0[0])
