"""Artist subsurface parameters (MaterialX standard_surface / OpenPBR) → the medium the
translucency model takes: reduced scattering σs′ and absorption σa (per scene unit).

``subsurface_color`` is the multiple-scattering albedo A, radius × scale the mean free path
ℓ; α′(A) inverts van de Hulst's total diffuse reflectance in Christensen & Burley's closed
form. Derivation and conventions: docs/model.md § delegate/shading/subsurface.py.
"""

from __future__ import annotations

import numpy as np

# Christensen & Burley 2015's fit of the inverted van de Hulst albedo (dimensionless)
_C0, _C1, _C2, _C3, _C4 = 4.09712, 4.20863, 9.59217, 41.6808, 17.7126
MIN_FREE_PATH = 1e-6        # scene units: a zero radius is a (nearly) opaque medium
MAX_ANISOTROPY = 0.95       # |g| kept below 1 (g → 1 makes σs′ vanish)


def single_scattering_albedo(multiple_scattering_albedo) -> np.ndarray:
    """α′ of the medium whose semi-infinite total diffuse reflectance is A (both in [0,1])."""
    a = np.clip(np.asarray(multiple_scattering_albedo, np.float64), 0.0, 1.0)
    root = np.sqrt(_C2 + _C3 * a + _C4 * a * a)
    return np.clip(1.0 - (_C0 + _C1 * a - root) ** 2, 0.0, 1.0)


def total_diffuse_reflectance(single_albedo) -> np.ndarray:
    """The forward direction of the fit (A from α′), by bisection on the monotone inverse:
    the test of :func:`single_scattering_albedo`, and the bench's expected reflectance."""
    target = np.clip(np.asarray(single_albedo, np.float64), 0.0, 1.0)
    lo, hi = np.zeros_like(target), np.ones_like(target)
    for _ in range(60):
        mid = (lo + hi) / 2
        below = single_scattering_albedo(mid) < target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return (lo + hi) / 2


def medium_from_albedo(color, mean_free_path, anisotropy: float = 0.0):
    """(σs′, σa) per scene unit, each (3,), for subsurface colour A and mean free path ℓ
    (scene units, per channel or one value)."""
    ell = np.maximum(np.broadcast_to(np.asarray(mean_free_path, np.float64), (3,)), MIN_FREE_PATH)
    g = float(np.clip(anisotropy, -MAX_ANISOTROPY, MAX_ANISOTROPY))
    reduced = single_scattering_albedo(np.broadcast_to(np.asarray(color, np.float64), (3,)))
    albedo = reduced / (1.0 - g + g * reduced)
    sigma_t = 1.0 / ell
    return albedo * sigma_t * (1.0 - g), (1.0 - albedo) * sigma_t
