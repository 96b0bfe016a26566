"""Thickness attenuation d·σ1·exp(−d·σ2) (numpy twin of
``glsl/include/attenuation.glsl``). No GL here.

Units: d and 1/σ in the same length unit (the caller converts per-mm coefficients with
the stage's metersPerUnit). Inputs are non-negative; the result is per RGB channel.

Modes (DESIGN §2.6), names as in settings.ATTENUATION_MODES:

* ``paper``    σ1 = σ_s, σ2 = σ_a — Banterle & Chalmers read literally; no clamp (it
  peaks at d = 1/σ_a, centimetres deep, and is unbounded when σ_a = 0).
* ``sigma_t``  σ1 = σ_s, σ2 = σ_t = σ_s + σ_a — exactly single scattering.
* ``sigma_tr`` σ1 = σ_s, σ2 = σ_tr = √(3 σ_a σ_t) — best fit to path-traced slabs.

The two physical modes are clamped per channel to ≤ the albedo σ_s/σ_t: every photon
of the scattered term has interacted at least once, and each interaction keeps only the
fraction σ_s/σ_t of its energy, so a slab never re-emits more than albedo × what it
receives. (``sigma_t`` satisfies it by itself — its maximum is albedo/e — but
``sigma_tr`` with σ_a → 0 grows like d·σ_s without bound.) σ_t = 0 gives albedo 0.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..settings import ATTENUATION_MODES

# the largest float32 (dimensionless optical depth): keeps d·σ1 finite so that
# (d·σ1)·exp(−d·σ2) is never inf·0
MAX_OPTICAL_DEPTH = float(np.finfo(np.float32).max)


class AttenuationMode(IntEnum):
    """Values of the GLSL ``ATTEN_*`` defines; names match settings.ATTENUATION_MODES."""

    PAPER = 0
    SIGMA_T = 1
    SIGMA_TR = 2


assert tuple(m.name.lower() for m in AttenuationMode) == ATTENUATION_MODES


def mode_id(name: str) -> int:
    """``"paper"|"sigma_t"|"sigma_tr"`` → the integer ``thickness_attenuation`` expects."""
    try:
        return int(AttenuationMode[name.upper()])
    except KeyError:
        raise ValueError(f"unknown attenuation mode {name!r} "
                         f"(known: {', '.join(ATTENUATION_MODES)})") from None


def sigma2_of(mode, sigma_s, sigma_a) -> np.ndarray:
    """The exponent coefficient σ2 of ``mode`` (an AttenuationMode or its name)."""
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

    Finite for d ∈ [0, 1e6] and σ ∈ [0, 1e4]; modes 1 and 2 are ≤ albedo.
    """
    mode = AttenuationMode(mode_id(mode) if isinstance(mode, str) else mode)
    d = np.asarray(d, float)
    sigma_s = np.asarray(sigma_s, float)
    if sigma_s.ndim:
        d = d[..., None]  # one thickness per point, σ per channel
    depth1 = np.minimum(d * sigma_s, MAX_OPTICAL_DEPTH)
    value = depth1 * np.exp(-d * sigma2_of(mode, sigma_s, sigma_a))
    if mode == AttenuationMode.PAPER:
        return value
    return np.minimum(value, albedo(sigma_s, sigma_a))
