"""Uniform refinement of subdivision-surface meshes (``--complexity medium`` and up).

Scheme: Loop subdivision on the *triangulated* cage, used for both ``catmullClark`` and
``loop`` meshes (a documented approximation: a Catmull-Clark limit surface differs
slightly from the Loop surface of its triangulated cage). Creases, corners and
``interpolateBoundary`` are ignored; boundary vertices stay where they are and boundary
edges split at their midpoint. Topology is welded by point position, so face-varying
data (uvs, colours) stays split: attributes of new vertices are the mean of the edge's
two drawn vertices. Normals are recomputed smooth.
"""

from __future__ import annotations

import numpy as np

LEVELS = {"low": 0, "medium": 1, "high": 2, "veryhigh": 3}
MAX_REFINED_TRIANGLES = 2_000_000       # stop refining beyond this many triangles
LOOP_EDGE_NEAR = 3.0 / 8.0              # Loop's edge-point weights
LOOP_EDGE_FAR = 1.0 / 8.0
ATTRIBUTES = ("colors", "opacity", "uvs")


def refine(geometry: dict, complexity: str) -> dict:
    """``geometry`` (read_mesh_geometry's fields) refined ``LEVELS[complexity]`` times."""
    out = dict(geometry)
    for _ in range(LEVELS.get(complexity, 0)):
        if len(out["indices"]) * 4 > MAX_REFINED_TRIANGLES:
            break
        out = _loop_once(out)
    return out


def _loop_once(g: dict) -> dict:
    pts = np.asarray(g["points"], np.float64)
    tris = np.asarray(g["indices"], np.int64)
    _, wid = np.unique(pts.round(7), axis=0, return_inverse=True)
    wid = wid.reshape(-1)
    n_weld = int(wid.max()) + 1
    wpos = np.zeros((n_weld, 3))
    wpos[wid] = pts
    # --- welded edges: opposite-vertex sums and counts ---
    corners = [(0, 1, 2), (1, 2, 0), (2, 0, 1)]
    we = np.concatenate([np.sort(wid[tris[:, [a, b]]], axis=1) for a, b, _ in corners])
    opp = np.concatenate([wid[tris[:, c]] for _, _, c in corners])
    wedges, winv = np.unique(we, axis=0, return_inverse=True)
    winv = winv.reshape(-1)
    count = np.bincount(winv, minlength=len(wedges))
    opp_sum = np.zeros((len(wedges), 3))
    np.add.at(opp_sum, winv, wpos[opp])
    mid = (wpos[wedges[:, 0]] + wpos[wedges[:, 1]]) / 2.0
    interior = (count == 2)[:, None]
    edge_pos = np.where(interior, LOOP_EDGE_NEAR * 2.0 * mid + LOOP_EDGE_FAR * opp_sum, mid)
    # --- vertex rule (boundary vertices fixed) ---
    valence = np.bincount(wedges.ravel(), minlength=n_weld).astype(np.float64)
    nbr_sum = np.zeros((n_weld, 3))
    np.add.at(nbr_sum, wedges[:, 0], wpos[wedges[:, 1]])
    np.add.at(nbr_sum, wedges[:, 1], wpos[wedges[:, 0]])
    beta = np.where(valence > 3, 3.0 / (8.0 * np.maximum(valence, 1)), 3.0 / 16.0)
    smooth = (1.0 - valence * beta)[:, None] * wpos + beta[:, None] * nbr_sum
    boundary = np.zeros(n_weld, bool)
    boundary[wedges[count != 2].ravel()] = True
    new_wpos = np.where(boundary[:, None], wpos, smooth)
    # --- drawn edges → new drawn vertices ---
    de = np.concatenate([np.sort(tris[:, [a, b]], axis=1) for a, b, _ in corners])
    dedges, dinv = np.unique(de, axis=0, return_inverse=True)
    dinv = dinv.reshape(-1).reshape(3, -1).T + len(pts)          # (T,3): ab, bc, ca
    dweld = np.sort(wid[dedges], axis=1)
    lookup = {tuple(e): i for i, e in enumerate(wedges)}
    edge_of = np.array([lookup[tuple(e)] for e in dweld], np.int64)
    points = np.concatenate([new_wpos[wid], edge_pos[edge_of]])
    a, b, c = tris.T
    ab, bc, ca = dinv.T
    new_tris = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c],
                               np.c_[ab, bc, ca]])
    out = dict(g, points=points.astype(np.float32), indices=new_tris.astype(np.uint32),
               face_ids=np.tile(np.asarray(g["face_ids"]), 4))
    for name in ATTRIBUTES:
        v = g.get(name)
        if v is not None and len(v) == len(pts):
            v = np.asarray(v, np.float32)
            out[name] = np.concatenate([v, (v[dedges[:, 0]] + v[dedges[:, 1]]) / 2.0])
    out["normals"] = _smooth_normals(points, new_tris, np.concatenate([wid, wid[dedges[:, 0]] * 0
                                                                       + n_weld + edge_of]))
    return out


def _smooth_normals(points, tris, weld) -> np.ndarray:
    fn = np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    acc = np.zeros((int(weld.max()) + 1, 3))
    for k in range(3):
        np.add.at(acc, weld[tris[:, k]], fn)
    n = acc[weld]
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(norm > 0, norm, 1.0)).astype(np.float32)
