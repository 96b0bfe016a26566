"""Numpy twin of ``glsl/include/translucency_tsm.glsl``: the translucent-shadow-map
kernel, the mip chain of the capture and the hierarchical gather.

The kernel is a diffusion source z_r = 1/σ_t′ beyond the entry along the light, with its
negative image z_r + 2z_b out beyond the entry (z_b = 2/(3σ_t′), index-matched), each
imaged across the exit point's extrapolated tangent plane (Jensen et al. 2001's dipole
when exit and entry share a plane; the first four terms of Donner & Jensen's multipole
for a slab's far side). The entry image counts with weight clamp(d_v/z_v, 0, 1), d_v its
depth behind the exit plane, so that on one plane (where it is the exit's own image) it
is not counted twice.
"""

from __future__ import annotations

import numpy as np

from .medium import EXTRAPOLATION, SOURCE_DEPTH

BLOCK = 3                  # block side in texels at every level (the shader's TSM_BLOCK)
LIT_COSINE = 0.15          # the shader's TSM_LIT_COSINE
FIRST_BOUNCE_LEVEL = 2     # the shader's TSM_FIRST_BOUNCE_LEVEL
GLOW_REMAINDER = 1e-3      # the shader's TSM_GLOW_REMAINDER
MAX_RHO_F = 0.95           # the shader's TSM_MAX_RHO_F


def interreflection_closure(rho, self_view) -> np.ndarray:
    """Twin of tsm_interreflection_closure: every bounce after the first as a geometric
    series, Σ(ρF)ⁿ = 1/(1 − ρF) — of what a surface of albedo ρ sends back out, the share
    F (the prim's mean self-view) lands on the prim again; ρF capped at MAX_RHO_F."""
    f = np.clip(np.asarray(self_view, np.float64), 0.0, 1.0)
    return 1.0 / (1.0 - np.minimum(np.asarray(rho, np.float64) * f, MAX_RHO_F))


def _pair(dp, r1s, zb2, tr):
    r1 = np.sqrt(r1s)
    r2s = r1s + zb2 * (2.0 * dp + zb2)
    r2 = np.sqrt(r2s)
    return dp * (1 + tr * r1) * np.exp(-tr * r1) / (r1s * r1) + \
        (dp + zb2) * (1 + tr * r2) * np.exp(-tr * r2) / (r2s * r2)


def kernel(xo, no, xi, to_light, sigma_s, sigma_a) -> np.ndarray:
    """K (1/length²) per channel, (..., 3): exitance at x_o per unit flux entering at x_i.
    Points (..., 3); σ (3,) per the same length unit."""
    s, a = np.asarray(sigma_s, np.float64), np.asarray(sigma_a, np.float64)
    st = np.maximum(s + a, 1e-12)
    zr, zb2 = SOURCE_DEPTH / st, 2.0 * EXTRAPOLATION / st
    tr, alpha = np.sqrt(3.0 * a * st), s / st
    L = np.asarray(to_light, np.float64)
    no = np.asarray(no, np.float64)
    dx = np.asarray(xo, np.float64) - np.asarray(xi, np.float64)
    dn = (dx * no).sum(-1)[..., None]
    dl = (dx * L).sum(-1)[..., None]
    r2 = (dx * dx).sum(-1)[..., None]
    c = (L * no).sum(-1)[..., None]
    floor2 = zr * zr * 0.25
    dp = np.maximum(dn + zr * c, 0.0)
    k = _pair(dp, np.maximum(r2 + 2 * zr * dl + zr * zr, floor2), zb2, tr)
    zv = zr + zb2
    dv = dn - zv * c
    wv = np.clip(dv / zv, 0.0, 1.0)
    k = k - wv * _pair(np.maximum(dv, 0.0), np.maximum(r2 - 2 * zv * dl + zv * zv, floor2),
                       zb2, tr)
    return alpha / (4 * np.pi) * np.maximum(k, 0.0)


def mip_chain(flux: np.ndarray, weighted_position: np.ndarray, levels: int):
    """Box means of the capture (flux (S, S, 3+), w·x and w (S, S, 4)): level l is the
    mean of 2^l × 2^l texels (what glGenerateMipmap builds)."""
    chain = [(np.asarray(flux, np.float64), np.asarray(weighted_position, np.float64))]
    for _ in range(1, levels):
        f, p = chain[-1]
        h, w = f.shape[0] // 2, f.shape[1] // 2

        def down(x, h=h, w=w):
            return x[:2 * h, :2 * w].reshape(h, 2, w, 2, -1).mean(axis=(1, 3))

        chain.append((down(f), down(p)))
    return chain


def walk(p, levels: int, size: int, subset: int | None = None):
    """The shader's visit order at level-0 texel position ``p`` (x, y): per level, the
    3×3 texels around the one p falls in, with the share of each the finer levels left:
    yields (level, texel (x, y), weight). ``subset`` (0..3): only the taps k ≡ subset
    (mod 4) of each block (k = x + 3y), weight ×4 (TSM_INTERLEAVE 4)."""
    p = np.asarray(p, np.float64)
    lo = hi = None
    for lev in range(levels):
        n = size >> lev
        c = np.floor(p / float(1 << lev)).astype(int)
        for k in range(BLOCK * BLOCK):
            if subset is not None and k % 4 != subset:
                continue
            t = c + (k % BLOCK - 1, k // BLOCK - 1)
            if np.any(t < 0) or np.any(t >= n):
                continue
            keep = 1.0
            if lo is not None:
                ov = np.maximum(np.minimum(t + 1.0, hi) - np.maximum(t.astype(float), lo), 0.0)
                keep = 1.0 - ov[0] * ov[1]
            if keep > 0:
                yield lev, t, keep * (1 if subset is None else 4)
        lo, hi = (c - 1) * 0.5, (c + BLOCK - 1) * 0.5


def bounce_irradiance(x, n, xi, ni, power, floor2) -> np.ndarray:
    """Irradiance at x (normal n) from a Lambertian emitter of power P at x_i (normal n_i)."""
    d = np.asarray(x, np.float64) - np.asarray(xi, np.float64)
    d2 = max(float(d @ d), floor2)
    c = max(float(np.asarray(ni) @ d), 0.0) * max(-float(np.asarray(n) @ d), 0.0)
    return np.asarray(power, np.float64) * c / (np.pi * d2 * d2)


def gather(p, xo, no, to_light, sigma_s, sigma_a, chain, levels: int, texel0: float = 1.0,
           reflected_chain=None, subset: int | None = None):
    """Exitance M at each exit point (rows of ``xo``/``no``) whose projection is ``p``
    (level-0 texel coordinates (x, y), one tile), and — with ``reflected_chain`` (mips of
    reflected power (S, S, 3+) and w·n (S, S, 3+)) — the one-bounce irradiance."""
    p = np.atleast_2d(np.asarray(p, np.float64))
    xo, no = np.atleast_2d(xo), np.atleast_2d(no)
    size = chain[0][0].shape[0]
    out, bounce = np.zeros((len(p), 3)), np.zeros((len(p), 3))
    for j in range(len(p)):
        for lev, t, keep in walk(p[j], levels, size, subset):
            flux, wpos = chain[lev]
            w = wpos[t[1], t[0]]
            if not w[3] > 0:
                continue
            xi = w[:3] / w[3]
            scale = float(4 ** lev) * keep
            out[j] += flux[t[1], t[0], :3] * scale * kernel(xo[j], no[j], xi, to_light,
                                                             sigma_s, sigma_a)
            if reflected_chain is not None and lev >= FIRST_BOUNCE_LEVEL:
                power, wn = reflected_chain[lev]
                bounce[j] += bounce_irradiance(xo[j], no[j], xi, wn[t[1], t[0], :3] / w[3],
                                               power[t[1], t[0], :3] * scale,
                                               texel0 * texel0 * 4 ** lev)
    return (out, bounce) if reflected_chain is not None else out


def glow_share(cos_l, lit):
    """1 where the surface term is off, 0 where it is fully on: 1 − lit·smoothstep(0,
    LIT_COSINE, n·L) (the shader's tsm_glow_share)."""
    t = np.clip(np.asarray(cos_l, np.float64) / LIT_COSINE, 0.0, 1.0)
    return 1.0 - np.asarray(lit, np.float64) * t * t * (3 - 2 * t)


def glow(p, xo, no, to_light, sigma_s, sigma_a, chain, levels: int, lit) -> np.ndarray:
    """Outgoing radiance of the glow: gather/π × (1 − lit·smoothstep(0, LIT_COSINE, n·L))."""
    share = glow_share((np.atleast_2d(no) * np.asarray(to_light)).sum(-1), lit)
    return gather(p, xo, no, to_light, sigma_s, sigma_a, chain, levels) * (share / np.pi)[:, None]


SS_SAMPLES = 4             # the shader's TSM_SS_SAMPLES
SS_REACH = 3.5             # the shader's TSM_SS_REACH
SS_FIRST = 0.5             # the shader's TSM_SS_FIRST


def single_scatter(x, v, n, to_light, irradiance, sigma_s, sigma_a, depth_inside, lit=0.0):
    """Twin of translucency_tsm.glsl's tsm_single_scatter: E·σ_s/(4π)·∫ e^(−σ_t(d_in + s))
    ds along the view ray y = x − v·s: midpoints of SS_SAMPLES bins over s ∈ [0,
    SS_REACH/σ_t,min], growing geometrically from SS_FIRST/σ_t,max; ``depth_inside(y)`` is the light's path through matter to y,
    or < 0 where y is not in the first segment of matter along the light."""
    s_, a_ = np.asarray(sigma_s, np.float64), np.asarray(sigma_a, np.float64)
    st = s_ + a_
    t_min = max(float(st.min()), 1e-12)
    t_max = max(float(st.max()), t_min)
    reach = SS_REACH / t_min
    first = min(SS_FIRST / t_max, reach / SS_SAMPLES)
    q = (reach / first) ** (1.0 / (SS_SAMPLES - 1))
    total = np.zeros(3)
    lo, hi = 0.0, first
    for _ in range(SS_SAMPLES):
        depth = 0.5 * (lo + hi)
        din = depth_inside(np.asarray(x, np.float64) - np.asarray(v, np.float64) * depth)
        if din >= 0.0:
            total += np.exp(-st * (din + depth)) * (hi - lo)
        lo, hi = hi, hi * q
    share = glow_share(float(np.dot(n, to_light)), lit)
    return np.asarray(irradiance, np.float64) * s_ / (4 * np.pi) * total * share


def glow_bounce(p, x, n, position_chain, power_chain, normal_chain, levels: int,
                texel0: float) -> np.ndarray:
    """Twin of translucency_tsm.glsl's tsm_glow_bounce at one receiver x (normal n) whose
    projection is ``p``: the 3×3-per-level walk over the glow capture's sums (mips as
    ``mip_chain`` builds them: means of 2^l × 2^l texels; rows [y, x]), each coarse texel
    minus exactly the children the finer level visited, emitters from level 0."""
    p = np.asarray(p, np.float64)
    size = position_chain[0].shape[0]
    total = np.zeros(3)
    prev_c = None
    for lev in range(levels):
        c = np.floor(p / float(1 << lev)).astype(int)
        scale = float(4 ** lev)
        for k in range(BLOCK * BLOCK):
            t = c + (k % BLOCK - 1, k // BLOCK - 1)
            if np.any(t < 0) or np.any(t >= (size >> lev)):
                continue
            pos = position_chain[lev][t[1], t[0], :4] * scale
            whole = pos[3]
            power = power_chain[lev][t[1], t[0], :3] * scale
            nrm = normal_chain[lev][t[1], t[0], :3] * scale
            if prev_c is not None:
                s2 = float(4 ** (lev - 1))
                for child in (2 * t + (dx, dy) for dy in (0, 1) for dx in (0, 1)):
                    if np.all(np.abs(child - prev_c) <= 1):
                        pos = pos - position_chain[lev - 1][child[1], child[0], :4] * s2
                        power = power - power_chain[lev - 1][child[1], child[0], :3] * s2
                        nrm = nrm - normal_chain[lev - 1][child[1], child[0], :3] * s2
            if not pos[3] > GLOW_REMAINDER * whole:
                continue
            total += bounce_irradiance(x, n, pos[:3] / pos[3], nrm / pos[3],
                                       np.maximum(power, 0.0), texel0 * texel0 * scale)
        prev_c = c
    return total
