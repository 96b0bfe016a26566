"""A DomeLight as a few directional lights (GL-free): median cut of its radiance into cells
of equal power, each cell a light along its power-weighted mean direction carrying the
cell's irradiance E = Σ L·Δω (Debevec's median cut, 2005).

The cut runs on the lat-long texels (``shading/dome.py``'s mapping) weighted by their solid
angle, splitting the cell whose angular extent is largest at the power median, to
``2^LEVELS`` leaves kept in tree order, so any power of two of them merges siblings into
that many lights (``merge``). A colour dome is cut as a uniform image. The renderer shades
the dome's surface term from its SH and each light's shadow gives that term's occlusion;
each light's translucent shadow map gives the glow (lighting/layout.py, light_loop.glsl).
"""

from __future__ import annotations

import numpy as np

from ..shading.dome import latlong_direction

LEVELS = 5                     # 32 leaves: merged to the plan's count (a power of two)
UNIFORM_ROWS = 128             # rows of the uniform image a colour dome is cut as


def median_cut(rgb: np.ndarray, world_from_dome=None, levels: int = LEVELS) -> np.ndarray:
    """(2^levels, 7) leaves of a lat-long radiance image (h, w, ≥3): world direction
    (unit), irradiance E (rgb) at normal incidence and solid angle (sr), in tree order."""
    rgb = np.asarray(rgb, float)[..., :3]
    h, w = rgb.shape[:2]
    lat_edges = 0.5 * np.pi - np.pi * np.arange(h + 1) / h
    solid = (2.0 * np.pi / w) * (np.sin(lat_edges[:-1]) - np.sin(lat_edges[1:]))
    power = rgb * solid[:, None, None]                       # L·Δω per texel
    weight = power.mean(axis=2) + 1e-12 * solid[:, None]     # ties: by solid angle
    d = latlong_direction(((np.arange(w) + 0.5) / w)[None, :], ((np.arange(h) + 0.5) / h)[:, None])
    if world_from_dome is not None:
        d = d @ np.asarray(world_from_dome, float)[:3, :3].T
    cells = [(0, h, 0, w)]
    for _ in range(levels):
        cells = [half for cell in cells for half in _split(cell, weight, solid)]
    out = []
    for r0, r1, c0, c1 in cells:
        e = power[r0:r1, c0:c1].sum(axis=(0, 1))
        wt = weight[r0:r1, c0:c1]
        mean = (d[r0:r1, c0:c1] * wt[..., None]).sum(axis=(0, 1))
        n = float(np.linalg.norm(mean))
        omega = float(solid[r0:r1].sum() * (c1 - c0))
        out.append([*(mean / n if n > 0 else d[(r0 + r1) // 2, (c0 + c1) // 2]), *e, omega])
    return np.asarray(out)


def uniform_leaves(radiance, world_from_dome=None, levels: int = LEVELS) -> np.ndarray:
    """The leaves of a colour dome (uniform radiance L)."""
    rows = UNIFORM_ROWS
    image = np.broadcast_to(np.asarray(radiance, float)[None, None, :3], (rows, 2 * rows, 3))
    return median_cut(image, world_from_dome, levels)


def merge(leaves: np.ndarray, count: int) -> np.ndarray:
    """``count`` lights (a power of two ≤ the leaves) from consecutive sibling leaves:
    their irradiance and solid angle summed, their direction the irradiance-weighted
    mean."""
    leaves = np.asarray(leaves, float)
    group = max(1, len(leaves) // max(count, 1))
    out = []
    for k in range(0, len(leaves), group):
        part = leaves[k:k + group]
        e = part[:, 3:6].sum(axis=0)
        wt = part[:, 3:6].mean(axis=1)
        mean = (part[:, :3] * wt[:, None]).sum(axis=0)
        n = float(np.linalg.norm(mean))
        out.append([*(mean / n if n > 0 else part[0, :3]), *e, part[:, 6].sum()])
    return np.asarray(out)


def cone_tan(solid_angle: float) -> float:
    """tan of the half-angle of the cone of ``solid_angle`` sr (2π(1 − cos α) = Ω): how
    soft a cell's shadow is."""
    cos = 1.0 - min(max(solid_angle, 0.0), 4.0 * np.pi) / (2.0 * np.pi)
    cos = max(cos, 1e-3)
    return float(np.sqrt(max(1.0 - cos * cos, 0.0)) / cos)


def _split(cell, weight, solid):
    """The cell cut in two at its power median, across its angularly longer side."""
    r0, r1, c0, c1 = cell
    rows, cols = r1 - r0, c1 - c0
    mid_row = (r0 + r1) // 2
    # angular extents: rows span π·rows/h; columns 2π·cols/w scaled by cos(latitude)
    h, w = weight.shape
    lat = 0.5 * np.pi - np.pi * (mid_row + 0.5) / h
    wide = 2.0 * np.pi * cols / w * max(np.cos(lat), 1e-3)
    tall = np.pi * rows / h
    if (wide >= tall and cols > 1) or rows <= 1:
        cum = np.cumsum(weight[r0:r1, c0:c1].sum(axis=0))
        k = int(np.clip(np.searchsorted(cum, cum[-1] / 2.0) + 1, 1, cols - 1))
        return (r0, r1, c0, c0 + k), (r0, r1, c0 + k, c1)
    cum = np.cumsum(weight[r0:r1, c0:c1].sum(axis=1))
    k = int(np.clip(np.searchsorted(cum, cum[-1] / 2.0) + 1, 1, rows - 1))
    return (r0, r0 + k, c0, c1), (r0 + k, r1, c0, c1)
