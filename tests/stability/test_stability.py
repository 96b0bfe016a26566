"""Stability suite: the cases where the seed model is known to break, each with a threshold.

Images are tiny (32–48 px) so the whole module stays well under a minute on llvmpipe.
"""

import dataclasses

import numpy as np
import pytest

from delegate.bench import scenes as S
from delegate.shading.medium import (
    medium_brdf,
    single_scattering_albedo,
    slab_reflectance_factor,
)
from delegate.shading.sh import fibonacci_sphere, project_cubemap_atlas, sh_irradiance

from .stability_scenes import object_mean, point_light, slab, with_ior, with_sigma

# the translucency model's own passes, not the per-prim plan (tests/delegate/translucency)
RENDER_DEFAULTS = {"quality": "final"}

pytestmark = pytest.mark.gl

# Largest change of the object-mean colour between two light directions 1° apart, as a
# fraction of the sweep's largest value per channel. Measured (32 px, N=16): ≤ 4.7% (blue, at
# 88°, where the back-lit region enters the view); a smooth term moves ≈ 1.7%·slope;
# a seam at the critical angle (SH of the zero vector) jumps by ≥ 20%.
SWEEP_MAX_STEP = 0.06
# Temporal flicker under a 1°/frame rotation: std over frames / mean of the object-mean
# translucency and of the SH coefficients (DC band), defaults vs a supersampled run.
FLICKER_MAX_REL_STD = 0.02
FLICKER_MAX_RATIO = 4.0
# Energy: π·L_out of a back-lit slab (Lambertian exit) never exceeds the irradiance E.
ENERGY_TOLERANCE = 1.01


def sweep(renderer_factory, material, angles, **settings):
    r = renderer_factory(width=32, pixel_samples=1, shadow_map_size=256, cube_face_size=16,
                         **settings)
    scene = S.build_scene("sphere")
    out = []
    for a in angles:
        snap = S.suite_snapshot(scene, S.light_towards(a), material)
        out.append(object_mean(r.render(snap, scene.camera, aovs=("color", "translucency"))))
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("ior,refraction", [(1.3, "enter"), (1.3, "paper"), (1.5, "paper")])
def test_light_sweep_0_to_180_has_no_jump(renderer_factory, ior, refraction):
    """1° steps, 0–180°, across the critical angle (50.3° at η=1.3, 41.8° at η=1.5: TIR)."""
    material = with_ior(S.translucent_material("skin1"), ior)
    values = sweep(renderer_factory, material, range(181), refraction=refraction)
    assert np.isfinite(values).all() and (values >= 0).all()
    steps = np.abs(np.diff(values, axis=0)).max(axis=0) / values.max(axis=0)
    assert steps.max() <= SWEEP_MAX_STEP, f"largest 1° jump {steps.max():.3f}"


def test_concave_torus_is_finite_and_thickness_bounded(renderer_factory):
    """Back-lit through the hole: the air gap is counted in d (the known limitation), but
    d never exceeds the bounding-box diagonal and the term stays finite and ≤ albedo·E."""
    r = renderer_factory(width=48, pixel_samples=1)
    scene = S.build_scene("torus")
    light = S.suite_light("torus", "back")
    f = r.render(S.suite_snapshot(scene, light, S.translucent_material("marble")), scene.camera,
                 aovs=("color", "translucency", "thickness"))
    lo, hi = scene.mesh.world_bounds()
    assert np.isfinite(f["color"]).all()
    assert f["thickness"].max() <= np.linalg.norm(hi - lo) * 1.01
    assert (f["translucency"] * np.pi <= S.IRRADIANCE * ENERGY_TOLERANCE).all()


@pytest.mark.parametrize("thickness", [0.3, 0.03, 0.003, 0.0003])
def test_thin_slab_goes_to_zero_smoothly(renderer_factory, thickness):
    """d → 0: the term is ≤ d·σ_s·E/π (T's first-order bound) and the lit face has no acne."""
    r = renderer_factory(width=32, pixel_samples=1)
    scene = slab(thickness)
    mat = S.translucent_material("skin1")
    back = S.suite_snapshot(scene, S.light_towards(180.0), mat)
    f = r.render(back, scene.camera, aovs=("color", "translucency", "direct"))
    trans = back.materials[mat.prim_path].translucent     # σ in the scene's units
    sigma_s, sigma_a = np.asarray(trans.sigma_s_scene), np.asarray(trans.sigma_a_scene)
    bound = thickness * sigma_s * S.IRRADIANCE / np.pi
    assert np.isfinite(f["color"]).all()
    assert (object_mean(f) <= bound * 1.05 + 1e-6).all()
    front = r.render(S.suite_snapshot(scene, S.light_towards(0.0), mat), scene.camera,
                     aovs=("color", "direct"))
    lit = object_mean(front, "direct")
    # the medium's reflectance at normal light and view, kept by a slab this thin
    # (delegate/shading/medium.py); acne would darken it
    albedo = single_scattering_albedo(sigma_s, sigma_a)
    expect = medium_brdf(1.0, 1.0, albedo) * S.IRRADIANCE * \
        slab_reflectance_factor(thickness, sigma_s, sigma_a)
    assert np.allclose(lit, expect, rtol=0.03, atol=1e-4), (lit, expect)


def test_thin_fin_is_finite(renderer_factory):
    r = renderer_factory(width=32, pixel_samples=1)
    scene = S.build_scene("fin")
    for light in ("front", "grazing", "back"):
        f = r.render(S.suite_snapshot(scene, S.suite_light("fin", light),
                                      S.translucent_material("skin1")), scene.camera,
                     aovs=("color", "translucency"))
        assert np.isfinite(f["color"]).all() and (f["color"] >= 0).all()


def test_light_inside_bounding_box(renderer_factory):
    """A point light in the torus hole (inside the bounds): finite, non-negative."""
    r = renderer_factory(width=32, pixel_samples=1)
    scene = S.build_scene("torus")
    snap = S.suite_snapshot(scene, point_light([0.0, 0.0, 0.0]), S.translucent_material("skin1"))
    snap = dataclasses.replace(snap, lights=(point_light([0.0, 0.0, 0.0]),))
    f = r.render(snap, scene.camera, aovs=("color", "translucency", "thickness"))
    for name in ("color", "translucency", "thickness"):
        assert np.isfinite(f[name]).all(), name
    assert (f["color"] >= 0).all()


@pytest.mark.parametrize("sigma", [0.0, 1e4])
def test_extreme_sigma_finite_and_energy_bounded(renderer_factory, sigma):
    r = renderer_factory(width=32, pixel_samples=1)
    scene = slab(0.3)
    mat = with_sigma(S.translucent_material("skin1"), sigma, sigma * 1e-3)
    f = r.render(S.suite_snapshot(scene, S.light_towards(180.0), mat), scene.camera,
                 aovs=("color", "translucency"))
    assert np.isfinite(f["color"]).all()
    assert (f["translucency"] * np.pi <= S.IRRADIANCE * ENERGY_TOLERANCE).all()


@pytest.mark.parametrize("preset", ["skin1", "marble", "wholemilk", "ketchup"])
def test_backlit_slab_never_emits_more_than_it_receives(renderer_factory, preset):
    """Default settings; normal incidence on the back face, Lambertian exit on the front:
    emitted power per area = π·L ≤ E."""
    r = renderer_factory(width=32, pixel_samples=1)
    for thickness in (0.05, 0.3, 1.0):
        scene = slab(thickness)
        f = r.render(S.suite_snapshot(scene, S.light_towards(180.0),
                                      S.translucent_material(preset)), scene.camera,
                     aovs=("color", "translucency"))
        assert (np.pi * object_mean(f) <= S.IRRADIANCE * ENERGY_TOLERANCE).all(), thickness


def rotating_sphere_flicker(renderer_factory, frames=8, **settings):
    r = renderer_factory(width=32, **settings)
    seed = r.settings.translucency_model == "banterle"
    scene = S.build_scene("sphere")
    mat = S.translucent_material("skin1")
    means, dc = [], []
    for k in range(frames):
        a = np.radians(k)
        m = np.eye(4)
        m[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
        mesh = dataclasses.replace(scene.mesh, world_from_object=m)
        snap = S.suite_snapshot(dataclasses.replace(scene, mesh=mesh), S.light_towards(120.0), mat)
        means.append(object_mean(r.render(snap, scene.camera, aovs=("color", "translucency"))))
        if seed:
            dc.append(r.sh_bands.read(mesh.prim_path, 1)[0, 0])   # the prim's SH DC term
        else:
            dc.append(np.ones(3))
    def rel(x):
        return float((np.std(x, axis=0) / np.mean(x, axis=0)).max())
    return rel(np.array(means)), rel(np.array(dc))


@pytest.mark.slow
def test_flicker_under_one_degree_rotation(renderer_factory):
    for model in ("tsm", "banterle"):
        pix, sh = rotating_sphere_flicker(renderer_factory, pixel_samples=2, cube_face_size=32,
                                          shadow_map_size=512, tsm_size=128,
                                          translucency_model=model)
        pix_ss, _sh_ss = rotating_sphere_flicker(renderer_factory, pixel_samples=4,
                                                cube_face_size=128, shadow_map_size=2048,
                                                tsm_size=512, translucency_model=model)
        assert pix <= FLICKER_MAX_REL_STD and sh <= FLICKER_MAX_REL_STD, (model, pix, sh)
        assert pix <= max(FLICKER_MAX_RATIO * pix_ss, 1e-3), (model, pix, pix_ss)


@pytest.mark.parametrize("n", [4, 16, 64])
def test_cube_face_seams_constant_field(n):
    """A constant cube (every texel 1) has E = π in every direction: no seam at face edges."""
    atlas = np.ones((n, 6 * n, 4), np.float32)
    coeffs = project_cubemap_atlas(atlas, n)
    e = sh_irradiance(coeffs, fibonacci_sphere(500))
    assert np.allclose(e, np.pi, rtol=1e-4)


def test_degenerate_normals_stay_finite(renderer_factory):
    r = renderer_factory(width=32, pixel_samples=1)
    scene = S.build_scene("sphere")
    normals = np.array(scene.mesh.normals)
    normals[::7] = 0.0                                  # zero-length normals
    mesh = dataclasses.replace(scene.mesh, normals=normals)
    for light in ("front", "back"):
        snap = S.suite_snapshot(dataclasses.replace(scene, mesh=mesh), S.suite_light("sphere", light),
                                S.translucent_material("skin1"))
        f = r.render(snap, scene.camera, aovs=("color", "translucency", "direct"))
        for name in ("color", "translucency", "direct"):
            assert np.isfinite(f[name]).all(), (light, name)
