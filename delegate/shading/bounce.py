"""One bounce off Lambertian emitters (numpy twin of ``glsl/include/rsm.glsl``'s sum):
the irradiance at x (normal n) from emitters of power P at x_i with normals n_i,
E = Σ P·max(n_i·d, 0)·max(−n·d, 0)/(π |d|⁴), d = x − x_i, |d|² floored at ``floor2``."""

from __future__ import annotations

import numpy as np

REMAINDER = 1e-3      # = rsm.glsl's RSM_REMAINDER
BLOCK = 5             # = RSM_BLOCK
BINS = (BLOCK + 1) // 2


def bounce_irradiance(x, n, positions, normals, powers, floor2: float = 0.0) -> np.ndarray:
    """(3,) irradiance at one receiver from (K, 3) emitters."""
    d = np.asarray(x, float)[None] - np.asarray(positions, float)
    d2 = np.maximum((d * d).sum(axis=1), floor2)
    cos_e = np.maximum((np.asarray(normals, float) * d).sum(axis=1), 0.0)
    cos_r = np.maximum(-(d @ np.asarray(n, float)), 0.0)
    return (np.asarray(powers, float) * (cos_e * cos_r / (np.pi * d2 * d2))[:, None]).sum(axis=0)


def gathered_irradiance(x, n, levels, clip, texel0: float) -> np.ndarray:
    """Numpy twin of ``rsm_irradiance``: the walk over one map's box mips (``levels``: per
    level the (position w·x, w), (w·n), power arrays (h, w, 4), level 0 first), the
    BLOCK² texels around x's projection at each, less what the finer level took of each
    (its sums binned by parent)."""
    size = levels[0][0].shape[0]
    c4 = np.asarray(clip, float) @ np.r_[np.asarray(x, float), 1.0]
    p = (c4[:2] / c4[3] * 0.5 + 0.5) * size
    e = np.zeros(3)
    bins, base = None, np.zeros(2, int)
    for level, (pos, nrm, pw) in enumerate(levels):
        side, scale = pos.shape[0], float(1 << (2 * level))
        c = np.floor(p / (1 << level)).astype(int)
        nxt = np.zeros((BINS, BINS, 10))
        nbase = (c - BLOCK // 2) >> 1
        for k in range(BLOCK * BLOCK):
            t = c + np.array([k % BLOCK, k // BLOCK]) - BLOCK // 2
            if (t < 0).any() or (t >= side).any():
                continue
            sums = np.r_[pos[t[1], t[0]], pw[t[1], t[0], :3], nrm[t[1], t[0], :3]] * scale
            up = (t >> 1) - nbase
            nxt[up[1], up[0]] += sums
            whole = sums[3]
            own = t - base
            if bins is not None and (own >= 0).all() and (own < BINS).all():
                sums = sums - bins[own[1], own[0]]
            if not sums[3] > REMAINDER * whole:
                continue
            e += bounce_irradiance(x, n, (sums[:3] / sums[3])[None], (sums[7:10] / sums[3])[None],
                                   np.maximum(sums[4:7], 0.0)[None],
                                   texel0 * texel0 * scale)
        bins, base = nxt, nbase
    return e
