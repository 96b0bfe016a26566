"""The surface colour of a translucent medium, from its coefficients (numpy twin of
``glsl/include/medium.glsl``).

The reflectance of the semi-infinite, index-matched, isotropic medium a JadeTranslucent
prim's ``sigmaS``/``sigmaA`` describe, from Chandrasekhar's H-function: ``h_function``
solves it (the reference), ``h_hapke`` is the closed form the shader evaluates and
``slab_reflectance_factor`` the share a finite thickness keeps.
Derivation: docs/model.md § delegate/shading/medium.py.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

H_NODES = 64                 # Gauss–Legendre nodes on [0, 1] of the H-function solve
H_ITERATIONS = 50            # Newton steps at most (stops at 1e-14 relative: 4–8 steps)
MIN_COSINE = 1e-3            # μ floor where a cosine divides (grazing view or light)
EXTRAPOLATION = 2.0 / 3.0    # z_b σ_t′: extrapolated boundary of an index-matched face (A = 1)
SOURCE_DEPTH = 1.0           # z_r σ_t′: the diffusion source one reduced free path deep
MAX_ALBEDO = 1.0 - 1e-7      # ϖ → 1 makes √(1−ϖ) vanish: the conservative limit


def single_scattering_albedo(sigma_s, sigma_a) -> np.ndarray:
    """ϖ = σ_s/(σ_s+σ_a) per channel (0 where σ_t = 0)."""
    s = np.asarray(sigma_s, np.float64)
    t = s + np.asarray(sigma_a, np.float64)
    return np.clip(np.divide(s, t, out=np.zeros_like(t), where=t > 0), 0.0, MAX_ALBEDO)


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n Gauss–Legendre nodes and weights on [0, 1] (Golub–Welsch: the eigenvalues of the
    Jacobi matrix; equal to ``numpy.polynomial.legendre.leggauss`` mapped to [0, 1], without
    importing ``numpy.polynomial``: start-up matters to a one-frame process)."""
    return _gauss_legendre(int(n))


@lru_cache(maxsize=8)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(1, n, dtype=np.float64)
    off = k / np.sqrt(4.0 * k * k - 1.0)
    x, v = np.linalg.eigh(np.diag(off, 1) + np.diag(off, -1))
    return 0.5 * (x + 1.0), v[0] ** 2          # Σ weights = 1 = the length of [0, 1]


@lru_cache(maxsize=256)
def _h_nodes(albedo: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H at the quadrature nodes: a few fixed-point sweeps, then Newton's method on
    F(h) = h·(√(1−ϖ) + ϖ/2·K h) − 1 (quadratic convergence, where the plain iteration
    needs ~1/√(1−ϖ) sweeps: thousands for marble's ϖ ≈ 0.999)."""
    mu, wt = gauss_legendre(H_NODES)
    root = np.sqrt(1.0 - albedo)
    kernel = 0.5 * albedo * mu[None, :] * wt[None, :] / (mu[:, None] + mu[None, :])
    h = np.ones_like(mu)
    for _ in range(4):
        h = 1.0 / (root + kernel @ h)
    for _ in range(H_ITERATIONS):
        s = root + kernel @ h
        step = np.linalg.solve(np.diag(s) + h[:, None] * kernel, h * s - 1.0)
        h = h - step
        if np.max(np.abs(step)) < 1e-14 * np.max(h):
            break
    return mu, wt, h


def h_function(mu, albedo) -> np.ndarray:
    """Chandrasekhar's H(μ) for isotropic scattering of albedo ϖ (broadcasting)."""
    mu, albedo = np.broadcast_arrays(np.asarray(mu, np.float64),
                                     np.clip(np.asarray(albedo, np.float64), 0.0, MAX_ALBEDO))
    out = np.empty(mu.shape)
    for a in sorted(set(albedo.ravel().tolist())):   # not np.unique: it imports numpy.ma
        sel = albedo == a
        nodes, wt, h = _h_nodes(float(a))
        m = mu[sel][:, None]
        out[sel] = 1.0 / (np.sqrt(1.0 - a) + 0.5 * a * (nodes * wt * h / (m + nodes)).sum(axis=1))
    return out


def h_hapke(mu, albedo) -> np.ndarray:
    """Hapke's approximation of H(μ) (the shader's): H ≈ 1/(1 − ϖμ(r₀ + (1−2r₀μ)/2 ·
    ln((1+μ)/μ))), r₀ = (1−γ)/(1+γ), γ = √(1−ϖ)."""
    mu = np.maximum(np.asarray(mu, np.float64), MIN_COSINE)
    a = np.clip(np.asarray(albedo, np.float64), 0.0, MAX_ALBEDO)
    g = np.sqrt(1.0 - a)
    r0 = (1.0 - g) / (1.0 + g)
    return 1.0 / (1.0 - a * mu * (r0 + 0.5 * (1.0 - 2.0 * r0 * mu) * np.log((1.0 + mu) / mu)))


def medium_brdf(cos_in, cos_out, albedo, h=h_hapke) -> np.ndarray:
    """f(μ_i, μ_o) in 1/sr: ϖ/(4π) H(μ_i) H(μ_o)/(μ_i+μ_o) (cosines clamped to MIN_COSINE)."""
    mi = np.maximum(np.asarray(cos_in, np.float64), MIN_COSINE)
    mo = np.maximum(np.asarray(cos_out, np.float64), MIN_COSINE)
    a = np.asarray(albedo, np.float64)
    return a / (4.0 * np.pi) * h(mi, a) * h(mo, a) / (mi + mo)


def directional_albedo(cos_in, albedo) -> np.ndarray:
    """Fraction of a collimated beam at μ_i that the half-space reflects: 1 − H(μ_i)√(1−ϖ)."""
    a = np.clip(np.asarray(albedo, np.float64), 0.0, MAX_ALBEDO)
    return 1.0 - h_function(cos_in, a) * np.sqrt(1.0 - a)


def medium_albedo(sigma_s, sigma_a) -> np.ndarray:
    """The medium's total diffuse reflectance (bihemispherical: uniform illumination), per
    channel — the colour a user sees under an overcast sky, and the surface's albedo for a
    uniform dome light."""
    a = single_scattering_albedo(sigma_s, sigma_a)
    mu, wt = gauss_legendre(32)
    out = [2.0 * float((directional_albedo(mu, c) * mu * wt).sum()) for c in np.atleast_1d(a)]
    return np.asarray(out).reshape(a.shape)


@lru_cache(maxsize=1024)
def medium_albedo_cached(sigma_s: tuple, sigma_a: tuple) -> tuple:
    """:func:`medium_albedo` of hashable per-channel tuples (materials are read often)."""
    return tuple(float(x) for x in medium_albedo(sigma_s, sigma_a))


def surface_albedo(trans) -> np.ndarray:
    """A TranslucentData's surface albedo under uniform light: the medium's total diffuse
    reflectance, or the authored diffuseColor when colorSource says so."""
    if not trans.medium_surface:
        return np.asarray(trans.diffuse_color, np.float64)
    return np.asarray(medium_albedo_cached(tuple(trans.sigma_s), tuple(trans.sigma_a)))


def _slab(chord, sigma_s, sigma_a):
    """σ_t, σ_tr, the chord, the source's depth z′ = min(z_r, chord/2) + z_b and the
    length L = chord + 2z_b between the extrapolated boundaries (the slab factors' terms)."""
    s, k = np.asarray(sigma_s, np.float64), np.asarray(sigma_a, np.float64)
    t = np.maximum(s + k, 1e-12)
    tr = np.sqrt(3.0 * k * t)
    c = np.maximum(np.asarray(chord, np.float64), 0.0)
    zp = np.minimum(SOURCE_DEPTH / t, 0.5 * c) + EXTRAPOLATION / t
    return t, tr, c, zp, c + 2.0 * EXTRAPOLATION / t


def slab_reflectance_factor(chord, sigma_s, sigma_a) -> np.ndarray:
    """How much of the semi-infinite reflectance a slab of thickness ``chord`` (along the
    light, same length unit as σ) keeps: the share of the light that interacts inside it,
    1 − e^(−σ_t·chord), times the share of its diffusion that returns through the lit face
    (1-D diffusion between extrapolated boundaries z_b outside each face, the source
    z = min(z_r, chord/2) deep): ``[sinh(σ_tr(L−z′))/sinh(σ_tr L)] / e^(−σ_tr z′)``,
    z′ = z + z_b, L = chord + 2z_b; → 1 as chord → ∞."""
    t, tr, c, zp, length = _slab(chord, sigma_s, sigma_a)
    x = np.maximum(length - zp, 0.0)
    # sinh(tr x)/sinh(tr L) · e^(tr z′) without overflow: e^(tr(x−L+z′)) (1−e^(−2tr x))/(1−e^(−2tr L))
    small = tr * length < 1e-4
    num = -np.expm1(-2.0 * tr * x)
    den = -np.expm1(-2.0 * tr * length)
    ratio = np.exp(tr * (x - length + zp)) * np.divide(num, den, out=np.ones_like(num),
                                                       where=den > 0)
    split = np.where(small, x / np.maximum(length, 1e-30), ratio)
    return np.clip(-np.expm1(-t * c) * split, 0.0, 1.0)


def slab_transmission_factor(chord, sigma_s, sigma_a) -> np.ndarray:
    """The share of the semi-infinite reflectance a slab of thickness ``chord`` passes to
    its far face, in the model of :func:`slab_reflectance_factor`:
    ``[sinh(σ_tr z′)/sinh(σ_tr L)] / e^(−σ_tr z′)`` times the interacting share. Where
    nothing is absorbed the two factors sum to the interacting share (z′/L + (L−z′)/L);
    → 0 as chord → ∞."""
    t, tr, c, zp, length = _slab(chord, sigma_s, sigma_a)
    small = tr * length < 1e-4
    num = -np.expm1(-2.0 * tr * zp)
    den = -np.expm1(-2.0 * tr * length)
    with np.errstate(over="ignore"):
        ratio = np.exp(tr * (2.0 * zp - length)) * np.divide(num, den, out=np.zeros_like(num),
                                                              where=den > 0)
    split = np.where(small, zp / np.maximum(length, 1e-30), ratio)
    return np.clip(-np.expm1(-t * c) * split, 0.0, 1.0)
