"""The per-prim plan's decisions on constructed cases (GL-free): thick → opaque, thin fin
→ transmission, small on screen → no glow pass, units never matter, hysteresis holds a
tier under a 1°/frame light sweep that would otherwise flicker."""

import itertools

import numpy as np
import pytest
import trimesh

from delegate.geometry.measure import inward_chords
from delegate.shading.presets import PRESETS
from delegate.translucency import plan as P
from delegate.translucency.tiers import TIERS, tier_names

BUDGET = 0.005
E = 3.0                                    # W/m²


def inputs(mesh, preset="skin1", mm_per_unit=1.0, px_per_mm=2.0, light_deg=30.0,
           vertex_ok=True):
    """PrimInputs of ``mesh`` (in units of ``mm_per_unit`` mm) lit by a distant light
    ``light_deg`` from the view (+Z) about +Y."""
    chords, normals, _, widths, areas, seen = inward_chords(mesh.vertices, mesh.faces)
    p = PRESETS[preset]
    a = np.radians(light_deg)
    radius = float(np.linalg.norm(mesh.vertices - mesh.bounds.mean(axis=0), axis=1).max())
    from delegate.shading.medium import medium_albedo
    return P.PrimInputs(tuple(np.array(p.sigma_s) * mm_per_unit),
                        tuple(np.array(p.sigma_a) * mm_per_unit), chords, normals, radius,
                        px_per_mm * mm_per_unit, ((np.array([np.sin(a), 0, np.cos(a)]), E),),
                        tuple(medium_albedo(p.sigma_s, p.sigma_a)), (0.0, 0.0, 1.0),
                        vertex_ok, widths, areas, None, seen)


def sphere(radius):
    return trimesh.creation.icosphere(subdivisions=3, radius=radius)


def test_the_tiers_are_ordered_cheapest_first_and_the_last_is_the_most_accurate():
    assert tier_names() == ("opaque", "transmission", "walk", "vertex")
    assert [TIERS[t].glow for t in tier_names()] == [False, False, True, True]
    assert P.RELMSE_EPSILON == pytest.approx(__import__(
        "delegate.reference.metrics", fromlist=["x"]).RELMSE_EPSILON)


def test_a_sphere_many_diffusion_lengths_across_is_opaque_and_a_small_one_glows():
    big = P.choose(inputs(sphere(60.0)), BUDGET)            # 12 cm of skin: ℓ = 3.7 mm
    assert big.tier == "opaque", big
    assert big.estimates["opaque"] < BUDGET
    small = P.choose(inputs(sphere(4.0), px_per_mm=30.0), BUDGET)
    assert TIERS[small.tier].glow, small
    assert small.estimates["opaque"] > 2 * BUDGET
    # the estimate falls with size, every material
    for preset in ("skin1", "ketchup", "marble"):
        est = [P.estimate_errors(inputs(sphere(r), preset))["opaque"] for r in (1, 4, 15, 60)]
        assert all(a > b for a, b in itertools.pairwise(est)), (preset, est)


def test_a_thin_backlit_fin_takes_the_transmission_tier():
    fin = trimesh.creation.box((200.0, 200.0, 0.3))         # 0.3 mm of skin, 20 cm across
    plan = P.choose(inputs(fin, light_deg=180.0, px_per_mm=1.0), BUDGET)
    assert plan.tier == "transmission", plan
    assert plan.estimates["opaque"] > BUDGET >= plan.estimates["transmission"]


def test_prims_small_on_screen_need_no_glow_pass():
    """A 6 cm ball of skin: seen from afar the glow around its terminator is below a
    pixel; up close it is not. (A thin part needs its glow whatever its size on screen:
    it reflects less than a thick one, the light passing through.)"""
    ball = sphere(30.0)
    near = P.choose(inputs(ball, px_per_mm=20.0, light_deg=150.0), BUDGET)
    far = P.choose(inputs(ball, px_per_mm=0.05, light_deg=150.0), BUDGET)
    assert TIERS[near.tier].glow and not TIERS[far.tier].glow, (near, far)
    assert far.cube == 0 and far.proxy == 0                 # no accumulation either


def test_the_plan_does_not_depend_on_the_stage_units():
    """The same 2 cm skin sphere authored in mm, cm and m (σ per unit and pixels per unit
    scale with it) gets the same estimates."""
    ref = P.estimate_errors(inputs(sphere(20.0)))
    for mm_per_unit in (10.0, 1000.0):
        s = sphere(20.0 / mm_per_unit)
        est = P.estimate_errors(inputs(s, mm_per_unit=mm_per_unit))
        for k in ref:
            assert est[k] == pytest.approx(ref[k], rel=1e-6, abs=1e-12), (mm_per_unit, k)


def test_budget_zero_and_allowed_tiers():
    p = inputs(sphere(60.0))
    assert P.choose(p, 0.0).tier == "vertex"
    assert P.choose(p, 0.0, allowed=("opaque", "transmission", "walk")).tier == "walk"
    assert P.choose(inputs(sphere(60.0), vertex_ok=False), 0.0).tier == "walk"
    assert P.choose(p, 0.0, allowed=("opaque",)).tier == "opaque"


def test_cube_and_proxy_follow_the_prims_pixels():
    assert P._cube(inputs(sphere(4.0), px_per_mm=5.0), 64, 5000) == (16, 3072)   # 20 px
    assert P._cube(inputs(sphere(4.0), px_per_mm=100.0), 64, 5000) == (64, 5000)
    assert P._cube(inputs(sphere(4.0), px_per_mm=0.5), 64, 5000) == (8, 768)


def _switch_angle(mesh, preset, px):
    """The first light angle (1° steps, front to back) at which the cheapest tier changes."""
    prev = None
    for deg in range(181):
        tier = P.choose(inputs(mesh, preset, px_per_mm=px, light_deg=deg), BUDGET).tier
        if prev is not None and tier != prev:
            return deg
        prev = tier
    return None


def test_hysteresis_holds_the_tier_under_a_one_degree_sweep(monkeypatch):
    """A light sweeping 1°/frame across the angle where the estimate crosses the budget,
    then rocking ±1° about it: with hysteresis the tier switches once; without it, every
    other frame."""
    mesh, preset, px = sphere(40.0), "skin1", 1.0
    deg = _switch_angle(mesh, preset, px)
    assert deg is not None
    frames = list(range(deg - 10, deg + 3)) + [deg + (1 if k % 2 else -1) for k in range(20)]

    def switches():
        tier, n = None, 0
        for d in frames:
            new = P.choose(inputs(mesh, preset, px_per_mm=px, light_deg=d), BUDGET, tier).tier
            n += tier is not None and new != tier
            tier = new
        return n
    assert switches() <= 1
    monkeypatch.setattr(P, "HYSTERESIS", 1.0)
    assert switches() >= 10


def test_the_vertex_tier_bounces_where_the_bounce_is_over_the_budget():
    """A 4 mm marble torus (its gaps within the capture kernel's reach, 8.5 mm) never
    bounces; a convex ball has nothing of itself to light; the 15 cm Stanford dragon in
    marble back-lit keeps its bounce (estimate over the budget: measured 0.0069 relMSE
    without it), the 10 cm bunny in skin drops it (measured 0.0003)."""
    from tests.conftest import require, shared_asset
    torus = trimesh.creation.torus(2.0, 0.7, major_sections=48, minor_sections=24)
    bead = P.choose(inputs(torus, "marble", px_per_mm=40.0, light_deg=150.0), BUDGET)
    assert (bead.tier, bead.bounce) == ("vertex", False) and "diffusion lengths" in bead.why
    ball = P.choose(inputs(sphere(50.0), "marble", px_per_mm=2.0, light_deg=133.0), BUDGET)
    assert ball.estimates["bounce"] == 0.0 and not ball.bounce
    dragon_ply = shared_asset("stanford_dragon_res3/dragon_vrip_res3.ply")
    require(dragon_ply.is_file(), f"{dragon_ply}: the Stanford dragon (../shared/assets)")
    from delegate.bench.speed import asset_mesh
    dragon = asset_mesh("dragon", 15.0).apply_scale(10.0)            # mm
    bunny = asset_mesh("bunny", 10.0).apply_scale(10.0)
    kept = P.choose(inputs(dragon, "marble", px_per_mm=1.7, light_deg=133.0), BUDGET)
    dropped = P.choose(inputs(bunny, "skin1", px_per_mm=2.3, light_deg=133.0), BUDGET)
    assert kept.bounce and kept.estimates["bounce"] > BUDGET, kept
    assert not dropped.bounce and "no bounce (estimated" in dropped.why, dropped
    assert P.choose(inputs(bunny, "skin1", px_per_mm=2.3, light_deg=133.0), 0.0).bounce


def test_quality_settings_resolve_and_remember_what_was_given():
    from delegate.errors import SettingsError
    from delegate.settings import RenderSettings
    s = RenderSettings()
    assert (s.quality, s.plan_budget, s.explicit) == ("auto", 0.005, frozenset())
    draft = s.with_overrides({"quality": "draft"})
    assert draft.plan_budget == 0.02
    assert draft.with_overrides({"errorBudget": "0.001"}).plan_budget == 0.001  # given wins
    assert s.with_overrides({"quality": "final", "errorBudget": "0.1"}).plan_budget == 0.0
    assert s.replace(cube_face_size=64).is_explicit("cube_face_size")       # even = default
    assert RenderSettings(cube_face_size=16).is_explicit("cube_face_size")
    assert not s.is_explicit("cube_face_size")
    assert "explicit" not in s.as_dict() and s.as_dict()["translucencyTier"] == "auto"
    for bad in ({"quality": "best"}, {"errorBudget": "-1"}, {"translucencyTier": "glow"}):
        with pytest.raises(SettingsError, match=next(iter(bad))):
            s.with_overrides(bad)
