"""Measures of a triangle mesh the translucency terms decide with (GL-free).

* ``mean_chord``: Cauchy's formula 4V/S — the mean length of the lines of an isotropic
  (uniformly random) field through a convex body, and what a dome's light crosses on its
  way through a translucent prim (``glsl/include/dome.glsl``).
* ``mean_edge``, ``vertex_areas``, ``is_convex``: whether a mesh resolves the tsm glow at its
  vertices, each vertex's share of the surface (the glow splat's power), and whether any
  part of it faces another (``passes/tsm_vertex_glow.py``).
* ``inward_chords``: the thickness distribution the translucency plan reads
  (``translucency/plan.py``): from area-weighted points of the surface, the distance along
  the inward normal to where the ray leaves the solid, and how wide the part is there.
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


CHORD_SAMPLES = 160           # surface points per mesh
CHORD_MAX_TRIANGLES = 1500    # rays are cast against a decimated copy above this
CHORD_CHUNK = 2048            # triangles per numpy block


def inward_chords(points, triangles, samples: int = CHORD_SAMPLES, seed: int = 0):
    """(chords (F,), normals (F,3), centres (F,3), widths (F,), areas (F,), seen (F,)) per
    face of the
    mesh (decimated to CHORD_MAX_TRIANGLES first: fast-simplification; the chords of a scan
    do not need its pores), in the mesh's own units: outward normals (counter-clockwise),
    areas, and, measured at ``samples`` area-weighted surface points and given to each face
    from its nearest one, the distance along −normal to the next surface (∞ where none: an
    open mesh), the part's lateral half-size (``lateral_radii``) and how much of its outward
    hemisphere sees the mesh itself (``self_view``). Every face carries its
    area, so sums over them are the surface's integrals (no sampling noise in what depends
    on the normal alone)."""
    empty = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
             np.zeros(0))
    p, tri = weld(points, triangles)
    if len(tri) == 0:
        return empty
    if len(tri) > CHORD_MAX_TRIANGLES:
        import fast_simplification
        p, tri = fast_simplification.simplify(p, tri, target_reduction=1.0 - CHORD_MAX_TRIANGLES
                                              / len(tri))
        p, tri = np.asarray(p, np.float64), np.asarray(tri, np.int64)
    a, b, c = _corners(p, tri)
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    keep = area > 0
    if not keep.any():
        return empty
    a, b, c, cross, area = a[keep], b[keep], c[keep], cross[keep], area[keep]
    rng = np.random.default_rng(seed)
    face = rng.choice(len(area), size=samples, p=area / area.sum())
    u, v = rng.random(samples), rng.random(samples)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    origin = a[face] + u[:, None] * (b[face] - a[face]) + v[:, None] * (c[face] - a[face])
    normal = cross[face] / area[face][:, None]
    extent = float(np.max(np.ptp(p, axis=0))) or 1.0
    best = _nearest_hits(origin, -normal, a, b, c, extent)
    widths = lateral_radii(origin, normal, best, a, b, c, extent)
    seen = self_view(origin, normal, a, b, c, extent)
    from scipy.spatial import cKDTree
    centres = (a + b + c) / 3.0
    normals = cross / area[:, None]
    # each face takes the nearest sample that faces the same way (a thin part's two sides
    # are close in space, not in normal)
    _, near = cKDTree(np.hstack([origin, normal * extent])).query(
        np.hstack([centres, normals * extent]))
    return best[near], normals, centres, widths[near], area / 2.0, seen[near]


SELF_VIEW_TILT = np.radians(50.0)   # the tilted rays of self_view, from the normal


def self_view(origin, normal, a, b, c, extent: float) -> np.ndarray:
    """The share of each sample's outward hemisphere that sees the mesh itself (its other
    parts, where light leaving it lands again: 0 on a convex mesh), from five rays: the
    normal and four tilted SELF_VIEW_TILT towards ±t1, ±t2, cosine-weighted."""
    t1, t2 = _tangents(normal)
    ct, st = np.cos(SELF_VIEW_TILT), np.sin(SELF_VIEW_TILT)
    start = origin + normal * (1e-5 * extent)
    dirs = [(normal, 1.0)] + [(ct * normal + st * t, ct) for t in (t1, -t1, t2, -t2)]
    hit_w = np.zeros(len(origin))
    for d, w in dirs:
        hit_w += w * np.isfinite(_nearest_hits(start, d, a, b, c, extent))
    return hit_w / sum(w for _, w in dirs)


def weld(points, triangles) -> tuple[np.ndarray, np.ndarray]:
    """Vertices at one position (within 1e-7 of the extent) merged: face-varying data
    splits a closed mesh into a triangle soup, which decimation would tear apart."""
    p = np.asarray(points, np.float64)
    tri = np.asarray(triangles, np.int64).reshape(-1, 3)
    if len(p) == 0:
        return p, tri
    step = (float(np.max(np.ptp(p, axis=0))) or 1.0) * 1e-7
    _, first, inverse = np.unique(np.round(p / step).astype(np.int64), axis=0,
                                  return_index=True, return_inverse=True)
    return p[first], inverse.reshape(-1)[tri]


def lateral_radii(origin, normal, chords, a, b, c, extent: float) -> np.ndarray:
    """The local part's lateral half-size at each sample: from the middle of its chord,
    the shortest distance to the surface along four directions across the normal (a
    sphere's radius, a cylinder's radius, a slab's half-width). ∞ chords (open meshes)
    measure from the sample itself."""
    t1, t2 = _tangents(normal)
    middle = origin - normal * np.where(np.isfinite(chords), chords / 2.0, 0.0)[:, None]
    out = np.full(len(origin), np.inf)
    for d in (t1, -t1, t2, -t2):
        out = np.minimum(out, _nearest_hits(middle, d, a, b, c, extent))
    return out


def _tangents(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit directions across each unit normal, and across each other."""
    t1 = np.cross(normal, np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0.0, 0.0]],
                                   [[0.0, 1.0, 0.0]]))
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-300)
    return t1, np.cross(normal, t1)


def _nearest_hits(o, d, a, b, c, extent: float) -> np.ndarray:
    """Nearest hit of each ray against every triangle, CHORD_CHUNK triangles at a time."""
    hit = np.full(len(o), np.inf)
    for lo in range(0, len(a), CHORD_CHUNK):
        hi = lo + CHORD_CHUNK
        hit = np.minimum(hit, _ray_hits(o, d, a[lo:hi], b[lo:hi], c[lo:hi], 1e-6 * extent))
    return hit


def _ray_hits(o, d, a, b, c, t_min: float) -> np.ndarray:
    """Nearest hit distance > t_min of each ray (o, d) against triangles (a, b, c), ∞ when
    none (Möller–Trumbore, both faces; written out per component on (rays, triangles)
    arrays: numpy's broadcast ``cross`` costs several times more)."""
    f = np.float32
    e1, e2 = (b - a).astype(f), (c - a).astype(f)
    d, o, a = d.astype(f), o.astype(f), a.astype(f)
    dx, dy, dz = (d[:, k:k + 1] for k in range(3))
    e1x, e1y, e1z = e1[:, 0], e1[:, 1], e1[:, 2]
    e2x, e2y, e2z = e2[:, 0], e2[:, 1], e2[:, 2]
    px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    ok = np.abs(det) > 1e-20
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0).astype(f)
    tx, ty, tz = (o[:, k:k + 1] - a[:, k] for k in range(3))
    u = (tx * px + ty * py + tz * pz) * inv
    qx, qy, qz = ty * e1z - tz * e1y, tz * e1x - tx * e1z, tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > t_min)
    return np.where(hit, t, np.inf).min(axis=1).astype(np.float64)
