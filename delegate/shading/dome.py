"""DomeLight radiance: the OpenEXR lat-long mapping UsdLux specifies, and the dome's SH
projection (numpy twins of ``glsl/include/dome.glsl``).

Lat-long (OpenEXR, the UsdLux DomeLight convention, pole along the dome's +Y): pixel
column u ∈ [0, 1) left to right is longitude φ = π − 2πu, row v ∈ [0, 1) top to bottom
latitude θ = π/2 − πv; the direction is (cos θ sin φ, sin θ, cos θ cos φ) in the dome's
frame, so the image centre looks along +Z and a quarter to its left along +X.
The dome's transform rotates that frame into the world (its translation is ignored).
"""

from __future__ import annotations

import numpy as np

from .sh import SH_COEFFICIENT_COUNT, Y00, sh_basis


def latlong_direction(u, v) -> np.ndarray:
    """Unit directions (..., 3) in the dome's frame of lat-long coordinates u, v."""
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    phi = np.pi - 2.0 * np.pi * u
    theta = 0.5 * np.pi - np.pi * v
    c = np.cos(theta)
    return np.stack([c * np.sin(phi), np.sin(theta), c * np.cos(phi)], axis=-1)


def latlong_uv(directions) -> np.ndarray:
    """(u, v) (..., 2) of unit directions in the dome's frame (inverse of the above)."""
    d = np.asarray(directions, float)
    phi = np.arctan2(d[..., 0], d[..., 2])
    theta = np.arcsin(np.clip(d[..., 1], -1.0, 1.0))
    return np.stack([(np.pi - phi) / (2.0 * np.pi) % 1.0, (0.5 * np.pi - theta) / np.pi], axis=-1)


def uniform_sh(radiance) -> np.ndarray:
    """SH coefficients (9, 3) of a uniform radiance L: L00 = L·4π·Y00, the rest 0."""
    out = np.zeros((SH_COEFFICIENT_COUNT, 3))
    out[0] = np.asarray(radiance, float) * 4.0 * np.pi * Y00
    return out


def project_latlong(rgb: np.ndarray, world_from_dome: np.ndarray | None = None) -> np.ndarray:
    """SH coefficients (9, 3) of a lat-long image (h, w, ≥3) of radiance, in world space:
    L_k = Σ radiance·Y_k(R·d)·Δω with each texel's exact solid angle
    Δω = (2π/w)·(sin θ_top − sin θ_bottom)."""
    h, w = rgb.shape[:2]
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    d = latlong_direction(u[None, :], v[:, None])
    if world_from_dome is not None:
        d = d @ np.asarray(world_from_dome, float)[:3, :3].T
    lat_edges = 0.5 * np.pi - np.pi * np.arange(h + 1) / h
    solid = (2.0 * np.pi / w) * (np.sin(lat_edges[:-1]) - np.sin(lat_edges[1:]))
    weights = sh_basis(d) * solid[:, None, None]
    return np.einsum("hwk,hwc->kc", weights, np.asarray(rgb, float)[..., :3])


def mean_radiance(sh_radiance) -> np.ndarray:
    """The mean radiance over the sphere of SH coefficients (9, 3): L00·Y00."""
    return np.asarray(sh_radiance, float)[0] * Y00
