"""delegate/shading/optics.py and glsl/include/optics.glsl: light refraction (with TIR
handled continuously) and Fresnel terms, GLSL against the numpy twin."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.shading import optics
from delegate.shading.optics import REFRACTION_MODES, RefractionMode

from .shading_helpers import glsl_defines, pack, random_unit

IOR = 1.3
FLOAT32_EPS = float(np.finfo(np.float32).eps)
MODES = [int(m) for m in RefractionMode]


def angle_between(a, b):
    """Angle (rad) between unit vectors, accurate for small angles."""
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=-1) / 2.0, 0.0, 1.0))


def in_plane_light(theta_deg):
    """Unit to-light vectors at ``theta`` from the normal +Z, in the XZ plane."""
    t = np.radians(theta_deg)
    return np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)


def test_mode_ids_match_settings_and_glsl_defines():
    defines = glsl_defines("include/optics.glsl")
    for name in REFRACTION_MODES:
        assert defines["REFRACT_" + name.upper()] == optics.mode_id(name)
    with pytest.raises(ValueError, match="unknown refraction mode 'bent'"):
        optics.mode_id("bent")


def random_refraction_inputs(rng, count, near_critical=200):
    """Random lights, normals, ior ∈ [1, 2.5] and modes, plus ``near_critical`` PAPER
    cases within ±0.5° of the critical angle."""
    to_light, n = random_unit(rng, count), random_unit(rng, count)
    ior = rng.uniform(1.0, 2.5, count)
    mode = rng.integers(0, 3, count)
    near_ior = rng.uniform(1.05, 2.5, near_critical)
    theta = np.degrees(np.arcsin(1 / near_ior)) + rng.uniform(-0.5, 0.5, near_critical)
    return (np.concatenate([to_light, in_plane_light(theta)]),
            np.concatenate([n, np.tile([0.0, 0.0, 1.0], (near_critical, 1))]),
            np.concatenate([ior, near_ior]),
            np.concatenate([mode, np.full(near_critical, int(RefractionMode.PAPER))]))


def test_glsl_refract_light_matches_numpy(glsl_eval):
    rng = np.random.default_rng(10)
    to_light, n, ior, mode = random_refraction_inputs(rng, 1000)
    eta = np.where(mode == RefractionMode.PAPER, ior, 1.0 / ior)
    k = optics.refraction_k(to_light, n, eta)
    assert np.sum((mode == RefractionMode.PAPER) & (k < 0)) > 100  # many TIR cases
    out = glsl_eval("refract_light", np.stack([pack(to_light, ior), pack(n, mode)], 1))
    ref = optics.refract_light(to_light, n, ior, mode)
    # rel 1e-5 / abs 1e-6, plus float32 rounding of k amplified by √k near k = 0:
    # |δR| ≈ |δk| / (2√|k|) with |δk| ≲ 2·ε32·η² (OFF mode is exact)
    amplified = np.where(mode == RefractionMode.OFF, 0.0,
                         FLOAT32_EPS * eta ** 2 / np.sqrt(np.maximum(np.abs(k), 1e-12)))
    tolerance = 1e-6 + 1e-5 * np.abs(ref) + amplified[:, None]
    assert np.sum(amplified > 1e-6) > 10  # the near-critical cases are in the set
    assert np.all(np.abs(out[:, 0, :3] - ref) <= tolerance)


def test_unit_ior_and_off_mode_return_the_light_direction():
    rng = np.random.default_rng(11)
    to_light, n = random_unit(rng, 500), random_unit(rng, 500)
    for mode in MODES:
        np.testing.assert_allclose(optics.refract_light(to_light, n, 1.0, mode), to_light,
                                   atol=1e-12)
    np.testing.assert_array_equal(
        optics.refract_light(to_light, n, IOR, RefractionMode.OFF), to_light)


def test_enter_mode_never_total_internally_reflects():
    rng = np.random.default_rng(12)
    to_light, n = random_unit(rng, 2000), random_unit(rng, 2000)
    ior = rng.uniform(1.0, 2.5, 2000)
    assert np.all(optics.refraction_k(to_light, n, 1.0 / ior) >= 0)
    r = optics.refract_light(to_light, n, ior, RefractionMode.ENTER)
    n_f = np.where(np.sum(n * to_light, axis=1, keepdims=True) > 0, n, -n)
    # R stays on the light's side, within the critical cone asin(1/ior) of n_f
    cone = np.arccos(np.clip(np.sum(r * n_f, axis=1), -1, 1))
    assert np.all(cone <= np.arcsin(1.0 / ior) + 1e-9)
    # and bends towards the normal: never further from it than L
    assert np.all(cone <= np.arccos(np.abs(np.sum(n * to_light, axis=1))) + 1e-9)


@pytest.mark.parametrize("step_deg, span_deg", [(0.01, 180.0), (1e-4, 1.0)])
def test_paper_mode_is_continuous_across_the_critical_angle(step_deg, span_deg):
    # R(θ) has a √ singularity at θc: the largest step of a sweep is the one ending at
    # θc, of ε with sin ε = √k ≈ √(η² sin 2θc Δθ) (0.0170 rad for 0.01° at η = 1.3). A
    # seam would be a step that does not shrink with Δθ (GLSL's zero vector: NaN, or a
    # fallback to L: 39.7°), so bound the step by 1.1·√(η² sin 2θc Δθ) at two Δθ (the
    # fine one only around θc).
    theta_c = np.arcsin(1.0 / IOR)
    centre = np.degrees(theta_c) if span_deg < 180 else 90.0
    theta = centre + np.arange(-span_deg / 2, span_deg / 2, step_deg)  # whole sweep or ±½°
    r = optics.refract_light(in_plane_light(theta), [0.0, 0.0, 1.0], IOR, RefractionMode.PAPER)
    steps = angle_between(r[1:], r[:-1])
    bound = 1.1 * np.sqrt(IOR ** 2 * np.sin(2 * theta_c) * np.radians(step_deg))
    assert np.all(np.isfinite(r))
    assert steps.max() <= bound
    assert steps.max() > 0.5 * bound  # the sweep does resolve the singular step


def test_glsl_paper_mode_sweep_is_continuous(glsl_eval):
    step_deg = 0.01
    theta = np.arange(0.0, 180.0, step_deg)
    count = len(theta)
    inputs = np.stack([pack(in_plane_light(theta), np.full(count, IOR)),
                       pack(np.tile([0.0, 0.0, 1.0], (count, 1)),
                            np.full(count, int(RefractionMode.PAPER)))], 1)
    r = glsl_eval("refract_light", inputs)[:, 0, :3]
    theta_c = np.arcsin(1.0 / IOR)
    bound = 1.1 * np.sqrt(IOR ** 2 * np.sin(2 * theta_c) * np.radians(step_deg))
    assert np.all(np.isfinite(r))
    assert angle_between(r[1:], r[:-1]).max() <= bound


def test_past_critical_angle_paper_mode_uses_the_grazing_tangent():
    theta = np.array([51.0, 60.0, 89.0])  # all beyond θc = 50.28° for η = 1.3
    r = optics.refract_light(in_plane_light(theta), [0.0, 0.0, 1.0], IOR, RefractionMode.PAPER)
    np.testing.assert_allclose(r, np.tile([1.0, 0.0, 0.0], (3, 1)), atol=1e-12)


def test_no_nan_for_extreme_geometry(glsl_eval):
    n = np.array([0.0, 0.0, 1.0])
    lights = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, 1, 1e-7], [1, 0, -1e-7]], float)
    lights /= np.linalg.norm(lights, axis=1, keepdims=True)
    ior, mode = np.meshgrid(np.linspace(1.0, 2.5, 7), MODES)
    cases = [(light, i, m) for light in lights for i, m in zip(ior.ravel(), mode.ravel())]
    to_light = np.array([c[0] for c in cases])
    iors = np.array([c[1] for c in cases])
    modes = np.array([c[2] for c in cases])
    ref = optics.refract_light(to_light, n, iors, modes)
    out = glsl_eval("refract_light", np.stack(
        [pack(to_light, iors), pack(np.tile(n, (len(cases), 1)), modes)], 1))[:, 0, :3]
    for r in (ref, out):
        assert np.all(np.isfinite(r))
        np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-6)


# --- Fresnel -----------------------------------------------------------------------

def test_fresnel_known_values():
    # η = n_t / n_i: 1.5 is air → glass, 1/1.5 glass → air
    assert optics.fresnel_dielectric(1.0, 1.5) == pytest.approx(0.04)
    assert optics.fresnel_dielectric(1.0, 1 / 1.5) == pytest.approx(0.04)
    assert optics.fresnel_dielectric(0.0, 1.5) == pytest.approx(1.0)
    assert optics.fresnel_dielectric(np.cos(np.radians(45)), 1.5) == pytest.approx(
        0.0503, abs=1e-4)  # textbook value, air → glass at 45°
    assert optics.fresnel_dielectric(np.cos(np.radians(60)), 1 / IOR) == 1.0  # TIR
    assert optics.fresnel_dielectric(np.cos(np.radians(60)), IOR) < 0.1  # entering: none
    assert optics.schlick(1.0, 1.5) == pytest.approx(0.04)
    assert optics.schlick(np.cos(np.radians(60)), 1 / IOR) == 1.0


def test_fresnel_is_reciprocal():
    cos_i = np.linspace(0.05, 1.0, 50)
    eta = 1.4
    cos_t = np.sqrt(1 - (1 - cos_i ** 2) / eta ** 2)
    np.testing.assert_allclose(optics.fresnel_dielectric(cos_i, eta),
                               optics.fresnel_dielectric(cos_t, 1 / eta), rtol=1e-12)


def test_glsl_fresnel_and_schlick_match_numpy(glsl_eval):
    rng = np.random.default_rng(13)
    cos_i = rng.uniform(0.0, 1.0, 1000)
    eta = np.where(rng.random(1000) < 0.5, rng.uniform(1.0, 2.5, 1000),
                   1.0 / rng.uniform(1.0, 2.5, 1000))
    out = glsl_eval("fresnel", pack(cos_i, eta))[:, 0]
    # near-grazing transmission (cos θt → 0) is ill-conditioned in float32: exclude it
    cos_t2 = 1 - (1 - cos_i ** 2) / eta ** 2
    good = np.abs(cos_t2) > 1e-4
    assert np.sum(cos_t2 < 0) > 100
    np.testing.assert_allclose(out[good, 0], optics.fresnel_dielectric(cos_i, eta)[good],
                               rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(out[good, 1], optics.schlick(cos_i, eta)[good],
                               rtol=1e-5, atol=1e-6)
    assert np.all((out[:, :2] >= 0) & (out[:, :2] <= 1))
