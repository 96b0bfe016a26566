"""The plan inside the Renderer (real EGL): what each tier runs and draws, that auto stays
within its budget of the most accurate tier, that explicit settings win, that plans are
re-decided only when an input moved, and that a tier switch under a light sweep changes
the image by no more than the budget."""

import dataclasses

import numpy as np
import pytest
import trimesh

from delegate.bench import scenes as S
from delegate.geometry.camera_math import look_at
from delegate.reference.metrics import mean_ratio, relmse
from delegate.shading.medium import (
    h_hapke,
    single_scattering_albedo,
    slab_transmission_factor,
)
from delegate.snapshot import CameraData, Projection, SceneSnapshot

pytestmark = pytest.mark.gl
BUDGET = 0.005


def spheres(radii_mm, centres_mm, preset="skin1", light_deg=30.0, eye_mm=(0, 0, 600),
            half_width_mm=150.0, subdivisions=3):
    """Spheres in a millimetre stage, a distant light ``light_deg`` from the view."""
    meshes = []
    for k, (r, c) in enumerate(zip(radii_mm, centres_mm)):
        tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=r)
        m = np.eye(4)
        m[:3, 3] = c
        meshes.append(dataclasses.replace(S.triangle_mesh(f"/World/s{k}", tm),
                                          world_from_object=m))
    eye = np.asarray(eye_mm, float)
    d = float(np.linalg.norm(eye))
    cam = CameraData("/cam", look_at(eye, [0, 0, 0], [0, 1, 0]), Projection.PERSPECTIVE,
                     50.0, 100.0 * half_width_mm / d, 100.0 * half_width_mm / d,
                     near=1.0, far=10 * d)
    material = S.translucent_material(preset)
    trans = dataclasses.replace(material.translucent, mm_per_unit=1.0)
    material = dataclasses.replace(material, translucent=trans)
    snap = SceneSnapshot("<planner>", 0.0, 0.001, "Y", tuple(meshes),
                         (S.light_towards(light_deg),), {material.prim_path: material},
                         {cam.prim_path: cam})
    return snap, cam


def test_each_prim_gets_its_plan_and_runs_only_its_tiers_passes(renderer_factory):
    """A 12 cm skin ball front-lit (many diffusion lengths across) is opaque: no light
    crosses it; a 12 mm one beside it glows (vertex tier); the stats say which and why."""
    snap, cam = spheres([60.0, 6.0], [(-70, 0, 0), (70, 0, 0)], light_deg=30.0)
    f = renderer_factory(width=96, pixel_samples=1).render(snap, cam,
                                                           aovs=("color", "translucency",
                                                                 "primId"))
    plans = f.stats["plans"]
    assert plans["/World/s0"]["tier"] == "opaque", plans
    assert plans["/World/s1"]["tier"] in ("walk", "vertex"), plans
    assert "≤" in plans["/World/s0"]["why"] and "over budget" in plans["/World/s1"]["why"]
    prim = f["primId"][..., 0]
    ids = sorted(set(np.unique(prim[prim >= 0]).astype(int).tolist()))
    assert len(ids) == 2
    trans = f["translucency"][..., :3].sum(axis=2)
    big, small = (prim == ids[0]), (prim == ids[1])
    if big.sum() < small.sum():
        big, small = small, big
    assert trans[big].max() == 0.0                      # opaque: no light crosses it
    assert trans[small].max() > 0.01
    assert f.stats["passes"]["tsm_capture"] == 1


def test_auto_is_within_its_budget_of_the_most_accurate_tier(renderer_factory):
    """Where the plan takes a cheaper tier, its image stays within the budget (relMSE)
    and the light it shows within √(2·budget) of the final image's."""
    tiers = set()
    for radii, light in (([60.0], 30.0), ([60.0], 150.0), ([20.0], 30.0)):
        snap, cam = spheres(radii, [(0, 0, 0)], light_deg=light, half_width_mm=80.0)
        auto = renderer_factory(width=96, pixel_samples=1).render(snap, cam)
        final = renderer_factory(width=96, pixel_samples=1, quality="final").render(snap, cam)
        a = final["color"][..., 3] > 0.5
        err = relmse(auto["color"][..., :3], final["color"][..., :3], a)
        ratio = mean_ratio(auto["color"][..., :3], final["color"][..., :3], a)
        tier = auto.stats["plans"]["/World/s0"]["tier"]
        assert err <= BUDGET, (radii, light, tier, err)
        assert all(abs(x - 1.0) <= np.sqrt(2 * BUDGET) for x in ratio), (radii, light, ratio)
        tiers.add(tier)
    assert "opaque" in tiers and len(tiers) > 1          # both a cheap and a glow tier ran


def test_the_transmission_term_is_its_numpy_twin(renderer_factory):
    """A 0.6 mm skin sheet lit from behind at normal incidence, its far face seen head on:
    the transmission tier's radiance is E/π · A(1) · T(d) (directional albedo, slab
    transmission, d the thickness the shadow map gives) within 2% in the middle."""
    tm = trimesh.creation.box((40.0, 40.0, 0.6)).subdivide_to_size(2.0)
    mesh = S.triangle_mesh("/World/fin", tm, smooth=False)
    snap, cam = spheres([1.0], [(0, 0, 0)], light_deg=180.0, half_width_mm=30.0)
    snap = dataclasses.replace(snap, meshes=(dataclasses.replace(mesh, world_from_object=np.eye(4)),))
    f = renderer_factory(width=64, pixel_samples=1, shadow_map_size=2048,
                         translucency_tier="transmission").render(
        snap, cam, aovs=("color", "translucency", "thickness"))
    mid = f["translucency"][24:40, 24:40, :3].reshape(-1, 3).mean(axis=0)
    d = float(np.median(f["thickness"][24:40, 24:40, 0]))
    assert 0.5 < d <= 0.6                                # the sheet, less the shadow bias
    p = snap.material_of(snap.meshes[0]).translucent
    alb = single_scattering_albedo(p.sigma_s_scene, p.sigma_a_scene)
    a = 1.0 - h_hapke(1.0, alb) * np.sqrt(1.0 - alb)
    t = slab_transmission_factor(d, p.sigma_s_scene, p.sigma_a_scene)
    expected = S.IRRADIANCE / np.pi * a * t
    np.testing.assert_allclose(mid, expected, rtol=0.02)


def test_explicit_settings_win_over_the_plan(renderer_factory):
    snap, cam = spheres([3.0], [(0, 0, 0)], light_deg=150.0, half_width_mm=10.0)
    auto = renderer_factory(width=48, pixel_samples=1).render(snap, cam)
    assert auto.stats["plans"]["/World/s0"]["tier"] == "vertex"
    off = renderer_factory(width=48, pixel_samples=1, tsm_vertex_glow="off").render(snap, cam)
    assert off.stats["plans"]["/World/s0"]["tier"] == "walk"
    forced = renderer_factory(width=48, pixel_samples=1,
                              translucency_tier="opaque").render(snap, cam)
    assert forced.stats["plans"]["/World/s0"]["tier"] == "opaque"
    assert forced.stats["passes"].get("tsm_capture", 0) == 0
    seed = renderer_factory(width=48, pixel_samples=1, translucency_model="banterle",
                            cube_face_size=32)
    plan = seed.render(snap, cam).stats["plans"]["/World/s0"]
    assert (plan["tier"], plan["cube"]) == ("walk", 32)
    planned = renderer_factory(width=48, pixel_samples=1, translucency_model="banterle")
    assert planned.render(snap, cam).stats["plans"]["/World/s0"]["cube"] < 32


def test_plans_are_redecided_only_when_an_input_moved(renderer_factory):
    snap, cam = spheres([3.0, 3.0], [(-5, 0, 0), (5, 0, 0)], light_deg=150.0,
                        half_width_mm=12.0)
    r = renderer_factory(width=48, pixel_samples=1)
    r.render(snap, cam)
    assert r.planner.decided == 2
    r.render(snap, cam)                                  # static: nothing re-decided
    assert r.planner.decided == 2
    turned = dataclasses.replace(snap, lights=(S.light_towards(152.0),))
    r.render(turned, cam)                                # the light moved 2°: both again
    assert r.planner.decided == 4


def test_a_far_prim_costs_no_accumulation_pass(renderer_factory):
    """The seed's model (an SH accumulation per glowing prim): a 6 cm skin ball close
    to the camera accumulates; the same ball 500 m away (its glow far below a pixel)
    runs none."""
    snap, cam = spheres([30.0, 30.0], [(0, 0, 0), (0, 0, -500_000.0)], light_deg=150.0,
                        half_width_mm=40.0)
    cam = dataclasses.replace(cam, far=1e7)
    f = renderer_factory(width=48, pixel_samples=1, translucency_model="banterle").render(
        snap, cam)
    plans = f.stats["plans"]
    assert plans["/World/s0"]["tier"] == "walk"
    assert plans["/World/s1"]["tier"] in ("opaque", "transmission")
    assert f.stats["passes"]["accumulate"] == 1


def test_a_tier_switch_under_a_light_sweep_changes_the_image_within_the_budget(
        renderer_factory):
    """An 8 cm skin ball, the light sweeping 1°/frame from front to back: the tier
    switches once, and at that frame the two tiers' images differ by ≤ the budget."""
    snap, cam = spheres([40.0], [(0, 0, 0)], light_deg=0.0, half_width_mm=50.0,
                        subdivisions=4)
    r = renderer_factory(width=64, pixel_samples=1)
    tiers = []
    for deg in range(0, 181, 1):
        lit = dataclasses.replace(snap, lights=(S.light_towards(float(deg)),))
        r.planner.plan(_layout(r, lit, cam), _prims(r, lit), _view(cam, 64), {})
        tiers.append(r.planner._plans["/World/s0"][1].tier)
    switches = [k for k in range(1, len(tiers)) if tiers[k] != tiers[k - 1]]
    assert len(switches) == 1, tiers
    k = switches[0]
    lit = dataclasses.replace(snap, lights=(S.light_towards(float(k)),))
    images = [renderer_factory(width=64, pixel_samples=1, translucency_tier=t).render(
        lit, cam)["color"] for t in (tiers[k - 1], tiers[k])]
    a = images[1][..., 3] > 0.5
    assert relmse(images[0][..., :3], images[1][..., :3], a) <= BUDGET


def _view(cam, width):
    from delegate.render.renderer import View
    return View.of(cam, width, width)


def _prims(r, snap):
    r.index.sync(snap, None, r.param)
    return [(g, snap.material_of(g.data)) for g in r.index.meshes.values()]


def _layout(r, snap, cam):
    from delegate.lighting.layout import layout_lights
    from delegate.render.renderer import _bounds
    return layout_lights(r._lights(snap, cam), _bounds(list(r.index.meshes.values())),
                         r.settings.shadow_map_size)
