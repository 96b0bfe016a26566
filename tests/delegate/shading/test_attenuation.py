"""delegate/shading/attenuation.py and glsl/include/attenuation.glsl: d·σ1·exp(−d·σ2)
in the three σ mappings, GLSL against the numpy twin; finite and energy-bounded."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from delegate.shading import attenuation
from delegate.shading.attenuation import ATTENUATION_MODES, AttenuationMode

from .shading_helpers import glsl_defines, pack

SIGMAS = [0.0, 1e-6, 1.0, 1e4]         # per length unit
THICKNESSES = [0.0, 1e-9, 1.0, 1e6]    # length units
MARBLE_S = np.array([2.19, 2.62, 3.00])      # mm⁻¹ (Jensen et al. 2001)
MARBLE_A = np.array([0.0021, 0.0041, 0.0071])


def glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, mode):
    inputs = np.stack([pack(d, mode), pack(sigma_s), pack(sigma_a)], axis=1)
    return glsl_eval("attenuation", inputs)[:, 0, :3]


def extreme_cases():
    """Every (d, σ_s, σ_a, mode) with d from THICKNESSES and per-channel σ from SIGMAS."""
    rows = list(itertools.product(THICKNESSES, SIGMAS, SIGMAS, range(3)))
    d, s, a, mode = (np.array(c, float) for c in zip(*rows))
    # spread σ over the channels so each channel sees a different combination
    sigma_s = np.stack([s, s[::-1], np.roll(s, 7)], axis=1)
    sigma_a = np.stack([a, np.roll(a, 3), a[::-1]], axis=1)
    return d, sigma_s, sigma_a, mode.astype(int)


def test_mode_ids_match_settings_and_glsl_defines():
    defines = glsl_defines("include/attenuation.glsl")
    for name in ATTENUATION_MODES:
        assert defines["ATTEN_" + name.upper()] == attenuation.mode_id(name)
    with pytest.raises(ValueError, match="unknown attenuation mode 'beer'"):
        attenuation.mode_id("beer")


def test_sigma2_of_each_mode():
    s, a = MARBLE_S, MARBLE_A
    np.testing.assert_array_equal(attenuation.sigma2_of("paper", s, a), a)
    np.testing.assert_allclose(attenuation.sigma2_of("sigma_t", s, a), s + a)
    np.testing.assert_allclose(attenuation.sigma2_of(AttenuationMode.SIGMA_TR, s, a),
                               np.sqrt(3 * a * (s + a)))


def test_formula_and_paper_peak():
    d = np.linspace(0.0, 2000.0, 20001)  # mm
    value = attenuation.thickness_attenuation(d, MARBLE_S, MARBLE_A, "paper")
    np.testing.assert_allclose(value, d[:, None] * MARBLE_S * np.exp(-d[:, None] * MARBLE_A))
    # the literal reading peaks at d = 1/σ_a (hundreds of mm for marble)
    np.testing.assert_allclose(d[np.argmax(value, axis=0)], 1 / MARBLE_A, rtol=1e-3)
    assert value.max() > 1  # unclamped: it creates energy


def test_glsl_matches_numpy_on_random_inputs(glsl_eval):
    rng = np.random.default_rng(20)
    count = 1000
    d = 10 ** rng.uniform(-3, 3, count)
    sigma_s = 10 ** rng.uniform(-4, 2, (count, 3))
    sigma_a = 10 ** rng.uniform(-5, 1, (count, 3))
    mode = rng.integers(0, 3, count)
    out = glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, mode)
    ref = np.stack([attenuation.thickness_attenuation(d[i], sigma_s[i], sigma_a[i], mode[i])
                    for i in range(count)])
    # exp(−x) carries x's float32 rounding: relative error ≈ ε32·x, so compare where
    # d·σ2 ≤ 80 (beyond, both are < 1e-30 and checked against the absolute bound)
    sigma2 = np.stack([attenuation.sigma2_of(m, s, a)
                       for m, s, a in zip(mode, sigma_s, sigma_a)])
    x = d[:, None] * sigma2
    tolerance = 1e-6 + (1e-5 + 2 * float(np.finfo(np.float32).eps) * x) * np.abs(ref)
    assert np.all(np.abs(out - ref) <= tolerance)


def test_finite_for_extreme_inputs(glsl_eval):
    d, sigma_s, sigma_a, mode = extreme_cases()
    ref = np.stack([attenuation.thickness_attenuation(d[i], sigma_s[i], sigma_a[i], mode[i])
                    for i in range(len(d))])
    out = glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, mode)
    for values in (ref, out):
        assert np.all(np.isfinite(values)) and np.all(values >= 0)
    np.testing.assert_allclose(out, ref, rtol=1e-5, atol=1e-6)


def test_physical_modes_never_exceed_albedo(glsl_eval):
    d, sigma_s, sigma_a, mode = extreme_cases()
    rng = np.random.default_rng(21)
    d = np.concatenate([d, 10 ** rng.uniform(-3, 4, 3000)])
    sigma_s = np.concatenate([sigma_s, 10 ** rng.uniform(-6, 4, (3000, 3))])
    sigma_a = np.concatenate([sigma_a, 10 ** rng.uniform(-8, 2, (3000, 3))])
    mode = np.concatenate([mode, rng.integers(1, 3, 3000)])
    physical = mode != AttenuationMode.PAPER
    albedo = attenuation.albedo(sigma_s, sigma_a)
    ref = np.stack([attenuation.thickness_attenuation(d[i], sigma_s[i], sigma_a[i], mode[i])
                    for i in range(len(d))])
    out = glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, mode)
    assert np.all(ref[physical] <= albedo[physical])
    assert np.all(out[physical] <= albedo[physical] * (1 + 1e-6))
    # the clamp is what bounds sigma_tr when σ_a → 0 (σ_tr → 0: d·σ_s grows unbounded)
    no_absorption = attenuation.thickness_attenuation(1e3, MARBLE_S, 0.0, "sigma_tr")
    np.testing.assert_array_equal(no_absorption, 1.0)


def test_sigma_t_is_single_scattering_bounded_by_albedo_over_e():
    d = np.linspace(0, 10, 1001)
    value = attenuation.thickness_attenuation(d, MARBLE_S, MARBLE_A, "sigma_t")
    albedo = MARBLE_S / (MARBLE_S + MARBLE_A)
    np.testing.assert_allclose(value.max(axis=0), albedo / np.e, rtol=1e-4)
