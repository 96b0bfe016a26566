"""The ``diffusion`` attenuation mode (delegate/shading/attenuation.py ↔
glsl/include/attenuation.glsl): twin on random and extreme inputs, its two limits
(single scattering when thin, the slab's diffusion transmittance ∝ e^(−σ_tr d) when
thick), finite and ≤ albedo."""

from __future__ import annotations

import numpy as np

from delegate.shading import attenuation
from delegate.shading.attenuation import AttenuationMode

from .test_attenuation import MARBLE_A, MARBLE_S, extreme_cases, glsl_attenuation

DIFFUSION = int(AttenuationMode.DIFFUSION)


def numpy_diffusion(d, sigma_s, sigma_a):
    return np.stack([attenuation.thickness_attenuation(d[i], sigma_s[i], sigma_a[i],
                                                       DIFFUSION) for i in range(len(d))])


def test_glsl_matches_numpy(glsl_eval):
    rng = np.random.default_rng(30)
    count = 1000
    d = 10 ** rng.uniform(-3, 3, count)
    sigma_s = 10 ** rng.uniform(-4, 2, (count, 3))
    sigma_a = 10 ** rng.uniform(-5, 1, (count, 3))
    out = glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, np.full(count, DIFFUSION))
    ref = numpy_diffusion(d, sigma_s, sigma_a)
    # exp(−τ) and exp(−r τ) carry τ's float32 rounding: relative error ≈ ε32·τ
    tau = d[:, None] * (sigma_s + sigma_a)
    tolerance = 1e-6 + (1e-4 + 4 * float(np.finfo(np.float32).eps) * tau) * np.abs(ref)
    assert np.all(np.abs(out - ref) <= tolerance)


def test_finite_and_at_most_albedo_for_extreme_inputs(glsl_eval):
    d, sigma_s, sigma_a, _ = extreme_cases()
    mode = np.full(len(d), DIFFUSION)
    ref = numpy_diffusion(d, sigma_s, sigma_a)
    out = glsl_attenuation(glsl_eval, d, sigma_s, sigma_a, mode)
    albedo = attenuation.albedo(sigma_s, sigma_a)
    for values in (ref, out):
        assert np.all(np.isfinite(values)) and np.all(values >= 0)
        assert np.all(values <= albedo * (1 + 1e-6))
    np.testing.assert_allclose(out, ref, rtol=1e-4, atol=1e-6)


def test_thin_limit_is_single_scattering():
    d = np.array([1e-6, 1e-4, 1e-3])   # mm: τ ≤ 3e-3
    thin = attenuation.thickness_attenuation(d, MARBLE_S, MARBLE_A, "diffusion")
    single = attenuation.thickness_attenuation(d, MARBLE_S, MARBLE_A, "sigma_t")
    np.testing.assert_allclose(thin, single, rtol=5e-3)


def test_thick_limit_is_the_slab_diffusion_glow():
    s, a = MARBLE_S, MARBLE_A
    sigma_tr = np.sqrt(3 * a * (s + a))
    d = np.array([60.0, 80.0])          # mm: σ_t d ≫ 1 and σ_tr d ≫ 1
    t = attenuation.thickness_attenuation(d, s, a, "diffusion")
    # exponential tail e^(−σ_tr d) (what sigma_t loses: it predicts e^(−σ_t d) ≈ 0)
    np.testing.assert_allclose(np.log(t[0] / t[1]), sigma_tr * 20.0, rtol=1e-6)
    alb = s / (s + a)
    r = np.sqrt(3 * (1 - alb))
    tb = attenuation.DIFFUSION_EXTRAPOLATION
    # the extrapolated-boundary slab in the thick limit: 2α·sinh(r(1+τb))·cosh(rτb)e^(−2rτb)
    c = 2 * alb * np.sinh(r * (1 + tb)) * np.cosh(r * tb) * np.exp(-2 * r * tb)
    np.testing.assert_allclose(t[0], c * np.exp(-sigma_tr * d[0]), rtol=1e-6)
    assert np.all(attenuation.thickness_attenuation(d, s, a, "sigma_t") < 1e-40)


def test_no_absorption_falls_off_like_one_over_depth():
    # σ_a = 0: r = 0, no exponential; the slab formula's limit (τ0+τb)/(τ+2τb)
    t = attenuation.thickness_attenuation(np.array([100.0, 1000.0]), 1.0, 0.0, "diffusion")
    tb = attenuation.DIFFUSION_EXTRAPOLATION
    np.testing.assert_allclose(t, (1 + tb) / (np.array([100.0, 1000.0]) + 2 * tb), rtol=1e-9)

