"""Thickness attenuation d·σ1·exp(−d·σ2) (numpy twin of
``glsl/include/attenuation.glsl``). No GL here.

d and 1/σ share one length unit; the result is per RGB channel. The modes are the
``attenuation`` setting's values (ATTENUATION_MODES); all but ``paper`` are clamped per
channel to the albedo σ_s/σ_t.
Modes and the clamp: docs/model.md § delegate/shading/attenuation.py.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

# the largest float32 (dimensionless optical depth): keeps d·σ1 finite so that
# (d·σ1)·exp(−d·σ2) is never inf·0
MAX_OPTICAL_DEPTH = float(np.finfo(np.float32).max)
# diffusion mode, in optical depths (1/σ_t): the dipole's source depth, the extrapolated
# boundary 2A/3 with A = 1 (index-matched), and the r·depth below which
# sinh(x)/x is taken from its series (float32 cancellation of 1 − e^(−2x))
DIFFUSION_SOURCE_DEPTH = 1.0
DIFFUSION_EXTRAPOLATION = 2.0 / 3.0
SINH_SERIES_BELOW = 1e-3
MULTIPLE_SERIES_BELOW = 1e-2   # optical depth: 1 − e^(−τ)(1 + τ) ≈ τ²/2 − τ³/3 below it


class AttenuationMode(IntEnum):
    """Values of the GLSL ``ATTEN_*`` defines; their names are the setting's values."""

    PAPER = 0
    SIGMA_T = 1
    SIGMA_TR = 2
    DIFFUSION = 3


ATTENUATION_MODES = tuple(m.name.lower() for m in AttenuationMode)


def mode_id(name: str) -> int:
    """``"paper"|"sigma_t"|"sigma_tr"|"diffusion"`` → the integer that
    ``thickness_attenuation`` expects."""
    try:
        return int(AttenuationMode[name.upper()])
    except KeyError:
        raise ValueError(f"unknown attenuation mode {name!r} "
                         f"(known: {', '.join(ATTENUATION_MODES)})") from None


def sigma2_of(mode, sigma_s, sigma_a) -> np.ndarray:
    """The exponent coefficient σ2 of ``mode`` (an AttenuationMode or its name);
    ``diffusion``: σ_t for thin d, σ_tr (returned) in the thick limit."""
    mode = AttenuationMode(mode_id(mode) if isinstance(mode, str) else mode)
    sigma_s = np.asarray(sigma_s, float)
    sigma_a = np.asarray(sigma_a, float)
    sigma_t = sigma_s + sigma_a
    if mode == AttenuationMode.PAPER:
        return sigma_a
    if mode == AttenuationMode.SIGMA_T:
        return sigma_t
    return np.sqrt(3.0 * sigma_a * sigma_t)


def albedo(sigma_s, sigma_a) -> np.ndarray:
    """Single-scattering albedo σ_s/σ_t, 0 where σ_t = 0."""
    sigma_s = np.asarray(sigma_s, float)
    sigma_t = sigma_s + np.asarray(sigma_a, float)
    return np.where(sigma_t > 0.0, sigma_s / np.where(sigma_t > 0.0, sigma_t, 1.0), 0.0)


def thickness_attenuation(d, sigma_s, sigma_a, mode) -> np.ndarray:
    """d·σ1·exp(−d·σ2) per channel: ``d`` has shape (...), σ (..., C) or (C,) → (..., C)
    (with scalar σ, d and the result share a shape); ``mode`` is one AttenuationMode
    (or its name) for the whole call.

    Finite for d ∈ [0, 1e6] and σ ∈ [0, 1e4]; modes 1–3 are ≤ albedo.
    """
    mode = AttenuationMode(mode_id(mode) if isinstance(mode, str) else mode)
    d = np.asarray(d, float)
    sigma_s = np.asarray(sigma_s, float)
    if sigma_s.ndim:
        d = d[..., None]  # one thickness per point, σ per channel
    if mode == AttenuationMode.DIFFUSION:
        return diffusion_attenuation(d, sigma_s, sigma_a)
    depth1 = np.minimum(d * sigma_s, MAX_OPTICAL_DEPTH)
    value = depth1 * np.exp(-d * sigma2_of(mode, sigma_s, sigma_a))
    if mode == AttenuationMode.PAPER:
        return value
    return np.minimum(value, albedo(sigma_s, sigma_a))


def sinh_ratio(r, c1, c2) -> np.ndarray:
    """sinh(r·c1)/sinh(r·c2) for 0 ≤ c1 ≤ c2, c2 > 0, r ≥ 0 (→ c1/c2 as r → 0), without
    overflow for any r·c2."""
    r, c1, c2 = (np.asarray(v, float) for v in (r, c1, c2))
    x1, x2 = r * c1, r * c2
    small = x2 < SINH_SERIES_BELOW
    series = c1 / c2 * (1.0 + x1 * x1 / 6.0) / (1.0 + x2 * x2 / 6.0)
    big = np.exp(x1 - x2) * (1.0 - np.exp(-2.0 * x1)) / np.where(small, 1.0,
                                                                   1.0 - np.exp(-2.0 * x2))
    return np.where(small, series, big)


def diffusion_attenuation(d, sigma_s, sigma_a) -> np.ndarray:
    """The ``diffusion`` mode (module doc), per channel, ≤ albedo."""
    sigma_t = np.asarray(sigma_s, float) + np.asarray(sigma_a, float)
    alb = albedo(sigma_s, sigma_a)
    tau = np.minimum(d * sigma_t, MAX_OPTICAL_DEPTH)
    # r = √(3(1 − α)) from σ_a/σ_t (1 − α cancels in float32 when α → 1)
    r = np.sqrt(3.0 * np.asarray(sigma_a, float) / np.where(sigma_t > 0.0, sigma_t, 1.0))
    r = np.where(sigma_t > 0.0, r, np.sqrt(3.0))
    tb = DIFFUSION_EXTRAPOLATION
    slab = alb * sinh_ratio(r, DIFFUSION_SOURCE_DEPTH + tb, tau + 2.0 * tb) * np.cosh(r * tb)
    e = np.exp(-tau)
    # P(≥ 2 interactions) = 1 − e^(−τ)(1 + τ); its series for small τ
    multiple = np.where(tau < MULTIPLE_SERIES_BELOW, tau * tau * (0.5 - tau / 3.0),
                        1.0 - e * (1.0 + tau))
    single = alb * tau * e
    return np.minimum((1.0 - multiple) * single + multiple * slab, alb)
