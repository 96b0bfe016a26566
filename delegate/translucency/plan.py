"""What one translucent prim needs (GL-free): the cheapest tier whose estimated error stays
within the error budget, from what the scene says (:class:`PrimInputs`, gathered by
``planner.py``). Each estimate is a relMSE against the most accurate tier in the metric's
own terms; a tier must also keep the light it shows, and hysteresis makes a slow sweep
switch once. The error model: docs/model.md § delegate/translucency/plan.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..shading.medium import slab_reflectance_factor, slab_transmission_factor
from ..shading.tsm import interreflection_closure
from .tiers import CHEAPEST, TIERS, estimated_tiers, glow_tiers, tier_names

SPREAD_RESIDUAL = 0.5         # share of a thin part's glow the local term misplaces
BAND_REACH = 1.0              # the band's e-folding width in λ (fitted with BAND_SHARE)
REACH_MAX = 0.5               # in −cosθ: a part narrower than 2λ glows through (T), not across
BAND_SHARE = 0.2              # glow at the terminator / (E/π · A): fitted on spheres of skin,
                              # ketchup and marble, 16–120 mm across (README)
PIXEL_FRACTION = 0.5          # ℓ below this many pixels: lateral transport is invisible
FLOOR = 0.001                 # what the glow tiers change on a lit surface however large:
                              # 0.0005–0.0011 on 6–12 cm spheres of skin, ketchup, marble
BOUNCE_MIN_LENGTHS = 2.0      # the vertex tier bounces from this radius in diffusion lengths
HYSTERESIS = 0.6              # a cheaper tier must estimate below this × budget
RELMSE_EPSILON = 0.01         # = reference.metrics.RELMSE_EPSILON (the metric the budget is
                              # in; not imported: record loads no reference code)


@dataclass(frozen=True)
class PrimInputs:
    sigma_s: tuple                 # σ_s′ per world unit (3)
    sigma_a: tuple                 # σ_a per world unit (3)
    chords: np.ndarray             # (K,) world units (∞: no far surface)
    normals: np.ndarray            # (K, 3) world, outward
    radius: float                  # bounding-sphere radius, world units
    px_per_unit: float             # pixels per world unit at the prim's distance
    lights: tuple = ()             # ((to_light (3,), irradiance W/m²), …) that can cross it
    albedo: tuple = (0.5, 0.5, 0.5)  # the surface term's albedo (the medium's reflectance)
    to_eye: tuple = (0.0, 0.0, 1.0)  # unit, prim centre → camera
    vertex_ok: bool = False        # the vertex gather qualifies (dense, closed, one instance)
    widths: np.ndarray | None = None  # (K,) lateral half-size of the part at each sample
                                   # (world; None: the prim's radius everywhere)
    areas: np.ndarray | None = None   # (K,) each sample's share of the surface (None: equal)
    slabs: tuple | None = None     # (T, K) (K, 3) of the chords when already known
    seen: np.ndarray | None = None  # (K,) share of each sample's outward hemisphere that
                                   # sees the prim itself (None: convex, 0)
    deforming: bool = False

    @property
    def diffusion_length(self) -> float:
        return diffusion_length(self.sigma_s, self.sigma_a)

    @property
    def radius_px(self) -> float:
        return self.radius * self.px_per_unit


@dataclass(frozen=True)
class PrimPlan:
    tier: str
    cube: int = 0                  # accumulation cube N (walk/vertex tiers, local lights)
    proxy: int = 0                 # cube-pass proxy triangle budget (0 = the mesh)
    estimates: dict = field(default_factory=dict, compare=False)
    why: str = ""
    bounce: bool = False           # vertex tier: its far-side glow bounces (see _bounces)
    self_view: float = field(default=0.0, compare=False)  # the mesh's mean F (the shader's
                                   # interreflection closure, 1/(1 − ρF))

    def as_dict(self) -> dict:
        return {"tier": self.tier, "cube": self.cube, "proxy": self.proxy,
                "bounce": self.bounce, "self_view": round(self.self_view, 4),
                "estimates": {k: round(v, 5) for k, v in self.estimates.items()},
                "why": self.why}


def estimate_errors(p: PrimInputs) -> dict[str, float]:
    """Estimated relMSE of each tier against ``vertex`` (see the module doc), in the
    metric's own terms: per visible surface sample (weighted by its projected area) and
    channel, ΔL² / (L² + ε) with L the radiance the most accurate tier shows there."""
    if not p.lights or len(p.chords) == 0:
        return {**{name: 0.0 for name in tier_names()},
                **{f"{t.name}_energy": 0.0 for t in estimated_tiers()}, "bounce": 0.0}
    ell = p.diffusion_length
    n = np.asarray(p.normals, float)
    unknown = ~np.isfinite(p.chords)           # no far surface found: an open mesh
    chords = np.where(unknown, 1e30, p.chords)
    widths = np.full(len(chords), p.radius) if p.widths is None else \
        np.minimum(np.where(np.isfinite(p.widths), p.widths, p.radius), p.radius)
    area = np.ones(len(chords)) if p.areas is None else np.asarray(p.areas, float)
    w = area * np.maximum(n @ np.asarray(p.to_eye, float), 0.0)   # projected area
    if not (w > 0).any():
        w = area.copy()
    keep = w > 0
    T, K = p.slabs if p.slabs is not None else slab_factors(chords, p.sigma_s, p.sigma_a)
    seen = np.zeros(len(chords)) if p.seen is None else np.asarray(p.seen, float)
    # the bounce and every later one (the shader's interreflection closure, 1/(1 − A·F))
    closure = interreflection_closure(p.albedo, closure_view(p.radius, p.sigma_s, p.sigma_a,
                                                             seen, area))
    r_all = np.maximum(widths, 1e-30)[:, None]          # the local part's half-size
    # lateral transport fades in between half and one and a half PIXEL_FRACTION of ℓ on
    # screen (a ramp, not a step: a dolly moves the estimate smoothly)
    lateral = float(np.clip(ell * p.px_per_unit / PIXEL_FRACTION - 0.5, 0.0, 1.0))
    # light crosses the terminator into the shadow over λ = √(ℓ/σ_t′) (the geometric mean
    # of the diffusion length and the transport mean free path: measured on spheres of
    # skin, ketchup and marble, 8–60 mm, to set how far the glow reaches), at BAND_SHARE
    # of E/π·A; the band curves with the part it lies on
    sigma_t = np.asarray(p.sigma_s, float) + np.asarray(p.sigma_a, float)
    sigma_tr = np.sqrt(3.0 * np.asarray(p.sigma_a, float) * sigma_t)
    lam = np.sqrt(1.0 / np.maximum(sigma_t * sigma_tr, 1e-30))[None, :]
    raw = np.maximum(np.minimum(REACH_MAX, BAND_REACH * lam / r_all) * lateral, 1e-30)
    # a band narrower than the samples' spacing in normal (~√(4π/K) rad) is widened to
    # it, its height lowered to keep its light: the estimate then moves smoothly as the
    # light turns instead of jumping as the band crosses rows of faces
    spacing = np.sqrt(4.0 * np.pi / max(len(p.chords), 1))
    wide = np.sqrt(raw ** 2 + spacing ** 2)
    height_all = np.where(raw > 1e-20, raw / wide, 0.0)
    reach_all = np.where(raw > 1e-20, wide, raw)
    n_all, T_all, area_all = n, T, area                 # every face (the bounce's far side)
    n, chords, w, unknown = n[keep], chords[keep], w[keep] / w[keep].sum(), unknown[keep]
    T, K, seen, r = T[keep], K[keep], seen[keep], r_all[keep]
    reach, height = reach_all[keep], height_all[keep]
    A = np.asarray(p.albedo, float)[None, :]
    # the local term puts a part's glow where the light crossed it; the diffusion spreads
    # it over min(d, ℓ), against the part's width, over which the lit pattern changes
    spread = SPREAD_RESIDUAL * np.minimum(1.0, np.minimum(chords[:, None], ell) / r) * lateral
    out = {**{name: 0.0 for name in tier_names()}, "bounce": 0.0}
    shown = np.zeros(3)                                       # Σ w·L of the accurate tier
    moved = {t.name: np.zeros(3) for t in estimated_tiers()}  # Σ w·ΔL
    for to_light, irradiance in p.lights:
        e = irradiance / np.pi
        cos = (n @ np.asarray(to_light, float))[:, None]
        lit = cos > 0.0
        surface = e * A * np.maximum(cos, 0.0)
        glow = e * A * T * np.abs(cos)                        # through a part, unlit side
        # diffused across the terminator, falling off as e^(−x/λ), x ≈ |cosθ|·w its
        # distance from it; the shadow side gains it, the lit side near it loses it
        band = e * A * BAND_SHARE * height * np.exp(-np.abs(cos) / reach)
        gain = np.where(lit, 0.0, band)                       # shadow side
        loss = np.where(lit, np.minimum(band, surface * K), 0.0)   # lit side
        accurate = np.where(lit, surface * K - loss, glow + gain)  # what `vertex` shows
        thin = np.where(lit, _rel(surface * (1.0 - K) + loss, accurate), 0.0)
        across = np.where(lit, 0.0, _rel(gain, accurate))
        missed = {t.name: t.missed(glow, spread) for t in estimated_tiers()}
        for name, miss in missed.items():
            err = np.where(lit, 0.0, _rel(miss, accurate)) + thin + across
            # where the thickness is unknown, assume the worst
            err = np.where(unknown[:, None], 1.0, np.minimum(err, 1.0))
            out[name] += float(w @ err.mean(axis=1))
        # the bounce: what the far side sends out (the light through its thin parts and
        # across the terminator; its mean radiance over all of it) lands on the parts that
        # see the prim itself and is reflected there
        c_all = n_all @ np.asarray(to_light, float)
        far = c_all <= 0.0
        if far.any() and seen.any():
            out_far = e * A[0] * (T_all[far] * -c_all[far, None] + BAND_SHARE
                                  * height_all[far] * np.exp(c_all[far, None] / reach_all[far]))
            sent = (area_all[far] @ out_far) / area_all[far].sum()
            bounce = closure * A * seen[:, None] * sent[None, :]
            out["bounce"] += float(w @ np.minimum(_rel(bounce, accurate + bounce),
                                                  1.0).mean(axis=1))
        # the light it shows: the lit side's loss is spread over all of it (where light
        # entered), the shadow side's gain is where it is seen; measured on the spheres, the
        # gain alone predicts the visible balance
        kept = np.where(lit, surface * (1.0 - K), 0.0) - gain
        shown += w @ np.where(lit, surface * K, glow + gain)
        for name, miss in missed.items():
            moved[name] += w @ (kept - np.where(lit, 0.0, miss))
    for name, delta in moved.items():           # the share of the light it gains or loses
        out[name] += FLOOR
        share = np.abs(delta) / np.maximum(shown, 1e-30)
        # where the thickness is unknown, the cheapest tier may lose all of it
        out[f"{name}_energy"] = 1.0 if unknown.any() and TIERS[name] is CHEAPEST else \
            float(np.max(np.where(shown > 0, share, 0.0)))
    return out


def slab_factors(chords, sigma_s, sigma_a) -> tuple[np.ndarray, np.ndarray]:
    """(T, K) per chord and channel: the 1-D slab's transmitted and kept shares (the
    light-independent part of the estimate; ∞ chords as thick)."""
    c = np.where(np.isfinite(chords), chords, 1e30)[:, None]
    return (slab_transmission_factor(c, sigma_s, sigma_a),
            slab_reflectance_factor(c, sigma_s, sigma_a))


def _rel(delta, value):
    """The metric's per-pixel term ΔL² / (L² + ε)."""
    return delta ** 2 / (value ** 2 + RELMSE_EPSILON)


def choose(p: PrimInputs, budget: float, previous: str | None = None,
           allowed: tuple[str, ...] | None = None, cube_max: int = 64,
           proxy_max: int = 5000, estimates: dict | None = None) -> PrimPlan:
    """The cheapest allowed tier within ``budget`` (0: the most accurate allowed), with
    hysteresis against ``previous``; cube N and proxy budget for the SH accumulation of its
    local lights. ``estimates``: :func:`estimate_errors` of ``p`` when already known (prims
    of one shape, material and size share them)."""
    allowed = tuple(t for t in tier_names() if allowed is None or t in allowed)
    est = estimates if estimates is not None else estimate_errors(p)
    prev_rank = TIERS[previous].rank if previous in TIERS else None
    if budget > 0.0:
        for name in allowed:
            if not TIERS[name].estimated:
                break
            bound = budget * (HYSTERESIS if prev_rank is not None and TIERS[name].rank < prev_rank
                              else 1.0)
            energy = np.sqrt(2.0 * bound)        # and the light it gains or loses
            if est[name] <= bound and est.get(f"{name}_energy", 0.0) <= energy:
                return PrimPlan(name, 0, 0, est,
                                f"{name}: estimated relMSE {est[name]:.4f} ≤ {bound:.4f}, "
                                f"energy {est.get(f'{name}_energy', 0.0):.3f} ≤ {energy:.3f}")
    best, why = _glow_tier(p, allowed, est, budget)
    cube, proxy = _cube(p, cube_max, proxy_max) if TIERS[best].glow else (0, 0)
    bounce = TIERS[best].vertex and _bounces(p)
    if bounce and budget > 0.0 and est.get("bounce", 0.0) <= budget:
        bounce = False
        why += f"; no bounce (estimated relMSE {est.get('bounce', 0.0):.4f} ≤ {budget:.4f})"
    elif TIERS[best].vertex:
        why += "; its glow bounces" if bounce else \
            f"; no bounce (radius < {BOUNCE_MIN_LENGTHS:g} diffusion lengths)"
    return PrimPlan(best, cube, proxy, est, why, bounce)


def _glow_tier(p: PrimInputs, allowed, est, budget) -> tuple[str, str]:
    """The glow tiers gather the same glow; the vertex gather adds the bounce and costs
    nothing while only the camera moves, so it is taken wherever the vertices carry it:
    the most accurate glow tier allowed whose needs the prim meets."""
    cheaper = ", ".join(f"{t.name} {est[t.name]:.4f} / energy "
                        f"{est.get(t.name + '_energy', 0.0):.3f}"
                        for t in estimated_tiers() if t.name in allowed)
    over = f"over budget {budget:.4f} ({cheaper})" if budget > 0 else "budget 0 (final)"
    for tier in reversed(glow_tiers()):
        if tier.name not in allowed:
            continue
        if tier.vertex and not p.vertex_ok:
            continue
        if tier.vertex:
            return tier.name, f"{tier.name}: {over}; its vertices carry the glow"
        reason = "its vertices are too coarse for the glow" if not p.vertex_ok else \
            "the vertex gather is off"
        return tier.name, f"{tier.name}: {over}; {reason}"
    return allowed[-1], f"{allowed[-1]}: the only tier allowed"


def _bounces(p: PrimInputs) -> bool:
    return bounces_at(p.radius, p.sigma_s, p.sigma_a)


def bounces_at(radius: float, sigma_s, sigma_a) -> bool:
    """Whether light crossing air from one part of a prim to another is the bounce's to
    carry. The capture's kernel already carries light across gaps within its reach (it
    gathers by distance, not along paths), so on a prim not much larger than its diffusion
    length — where every gap is within reach — the bounce (and the interreflection
    closure) would count that light twice (measured: a 2 mm marble torus front-lit, relMSE
    0.285 with the bounce against 0.218 without; the centimetre figures gain from it)."""
    return radius >= BOUNCE_MIN_LENGTHS * diffusion_length(sigma_s, sigma_a)


def closure_view(radius: float, sigma_s, sigma_a, seen, areas) -> float:
    """F of the interreflection closure (include/translucency_tsm.glsl): the area-weighted
    mean share of the outward hemisphere that sees the prim itself, where light crossing
    air between its parts is the bounce's to carry (``bounces_at``); else 0."""
    if seen is None or not len(seen) or not bounces_at(radius, sigma_s, sigma_a):
        return 0.0
    w = np.ones(len(seen)) if areas is None else np.asarray(areas, float)
    return float(w @ np.asarray(seen, float)) / max(float(w.sum()), 1e-30)


def diffusion_length(sigma_s, sigma_a) -> float:
    """1/σ_tr of the clearest channel (world units; ∞ without absorption)."""
    s, a = np.asarray(sigma_s, float), np.asarray(sigma_a, float)
    tr = float(np.min(np.sqrt(3.0 * a * (s + a))))
    return np.inf if tr <= 0.0 else 1.0 / tr


def _cube(p: PrimInputs, cube_max: int, proxy_max: int) -> tuple[int, int]:
    """Cube N: its texels need not be finer than the prim's pixels (radius / 2 per face
    side, at least 8: the 9 SH coefficients are band-limited); proxy: two triangles per
    cube texel (finer ones are sub-texel)."""
    n = int(min(cube_max, max(8, 2 ** int(np.ceil(np.log2(max(p.radius_px / 2.0, 1.0)))))))
    proxy = int(min(proxy_max, 12 * n * n)) if proxy_max > 0 else 0
    return n, proxy
