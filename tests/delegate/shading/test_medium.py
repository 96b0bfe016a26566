"""The medium's surface colour (delegate/shading/medium.py, glsl/include/medium.glsl):
Chandrasekhar's H-function against its own integral identities, Hapke's closed form
against the solve, the GLSL twins against numpy, and the slab factor's limits."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.shading import medium as M
from delegate.shading.presets import PRESETS

from .shading_helpers import pack

ALBEDOS = (0.1, 0.5, 0.9, 0.99, 0.999)
GL_ALBEDO_TOL = 2e-4


def test_h_function_satisfies_the_zeroth_moment_identity():
    # ∫₀¹ H(μ) dμ = (2/ϖ)(1 − √(1−ϖ)) (Chandrasekhar 1950, eq. 28 of ch. V)
    x, w = np.polynomial.legendre.leggauss(200)
    mu, wt = 0.5 * (x + 1), 0.5 * w
    for a in ALBEDOS:
        h0 = float((M.h_function(mu, a) * wt).sum())
        assert h0 == pytest.approx(2.0 / a * (1.0 - np.sqrt(1.0 - a)), rel=2e-4)


def test_h_function_conservative_limit():
    # H(1) for ϖ = 1 is 2.9078 (Chandrasekhar's table)
    assert M.h_function(1.0, 1.0 - 1e-7) == pytest.approx(2.9078, rel=2e-3)


def test_hapke_is_within_one_percent_of_the_solve():
    mu = np.linspace(0.0, 1.0, 201)[1:]
    for a in ALBEDOS:
        err = np.abs(M.h_hapke(mu, a) / M.h_function(mu, a) - 1.0).max()
        assert err < 0.01, (a, err)


def test_brdf_integrates_to_the_directional_albedo():
    x, w = np.polynomial.legendre.leggauss(96)
    mu, wt = 0.5 * (x + 1), 0.5 * w
    for a in ALBEDOS[:-1]:
        for mu0 in (0.2, 0.6, 1.0):
            f = M.medium_brdf(mu0, mu, a, h=M.h_function)
            assert 2 * np.pi * float((f * mu * wt).sum()) == \
                pytest.approx(float(M.directional_albedo(mu0, a)), rel=1e-4)


def test_medium_albedo_orders_the_presets_as_their_absorption():
    skin = M.medium_albedo(PRESETS["skin1"].sigma_s, PRESETS["skin1"].sigma_a)
    assert skin[0] > skin[1] > skin[2]                 # skin is red: σ_a grows to blue
    marble = M.medium_albedo(PRESETS["marble"].sigma_s, PRESETS["marble"].sigma_a)
    assert np.all(marble > 0.85) and np.all(marble < 1.0)
    assert M.medium_albedo([1.0], [0.0])[0] == pytest.approx(1.0, abs=2e-3)


def test_slab_factor_limits():
    s, a = np.array([0.74]), np.array([0.032])
    assert M.slab_reflectance_factor(1e4, s, a)[0] == pytest.approx(1.0, abs=1e-9)
    chords = np.array([0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0])
    f = np.array([M.slab_reflectance_factor(c, s, a)[0] for c in chords])
    assert np.all(np.diff(f) > 0) and f[2] < 0.5
    # optically thin: what interacts (≈ σ_t·chord), about half of it returning
    assert 0.4 < f[0] / (0.772 * 0.01) < 0.7
    # conservative medium, thick: (L − z′)/L of the interacting share
    t = 1.0
    L = 3.0 + 2 * M.EXTRAPOLATION / t
    expect = (L - (M.SOURCE_DEPTH + M.EXTRAPOLATION) / t) / L * (1 - np.exp(-3.0))
    assert M.slab_reflectance_factor(3.0, [1.0], [0.0])[0] == pytest.approx(expect, rel=1e-6)


def test_slab_transmission_limits():
    s, a = [0.77], [0.002]
    assert M.slab_transmission_factor(1e4, s, a)[0] == pytest.approx(0.0, abs=1e-9)
    chords = np.array([0.5, 1.0, 2.0, 5.0, 20.0])
    f = np.array([M.slab_transmission_factor(c, s, a)[0] for c in chords])
    assert np.all(np.diff(f[2:]) < 0) and f[0] < f[2]   # rises while thin, falls once thick
    # conservative medium: reflected + passed = the interacting share, z′/L passed
    for c in (0.3, 3.0, 30.0):
        r = M.slab_reflectance_factor(c, [1.0], [0.0])[0]
        t = M.slab_transmission_factor(c, [1.0], [0.0])[0]
        assert r + t == pytest.approx(-np.expm1(-c), rel=1e-9)
    L = 3.0 + 2 * M.EXTRAPOLATION
    expect = (M.SOURCE_DEPTH + M.EXTRAPOLATION) / L * (1 - np.exp(-3.0))
    assert M.slab_transmission_factor(3.0, [1.0], [0.0])[0] == pytest.approx(expect, rel=1e-6)
    # absorbing: what leaves both faces (the factors scale the semi-infinite albedo) is
    # less than what interacts
    r, t = (f(3.0, [1.0], [0.05])[0] for f in (M.slab_reflectance_factor,
                                               M.slab_transmission_factor))
    assert M.medium_albedo([1.0], [0.05])[0] * (r + t) < 1 - np.exp(-3.05) - 0.05


def test_glsl_medium_functions_match_numpy(glsl_eval):
    rng = np.random.default_rng(7)
    n = 200
    mu = rng.uniform(0.0, 1.0, n)
    mo = rng.uniform(0.0, 1.0, n)
    alb = rng.uniform(0.0, 0.999, (n, 3))
    h = glsl_eval("medium_h", np.stack([pack(mu), pack(alb)], 1))[:, 0, :3]
    assert np.allclose(h, M.h_hapke(mu[:, None], alb), rtol=GL_ALBEDO_TOL, atol=1e-6)
    f = glsl_eval("medium_brdf", np.stack([pack(mu, mo), pack(alb)], 1))[:, 0, :3]
    assert np.allclose(f, M.medium_brdf(mu[:, None], mo[:, None], alb), rtol=1e-3, atol=1e-6)
    chord = rng.uniform(0.0, 30.0, n)
    s = rng.uniform(0.05, 3.0, (n, 3))
    a = rng.uniform(0.0005, 1.0, (n, 3))
    k = glsl_eval("slab_factor", np.stack([pack(chord), pack(s), pack(a)], 1))[:, 0, :3]
    assert np.allclose(k, M.slab_reflectance_factor(chord[:, None], s, a), rtol=2e-3, atol=2e-4)
    t = glsl_eval("slab_transmission", np.stack([pack(chord), pack(s), pack(a)], 1))[:, 0, :3]
    assert np.allclose(t, M.slab_transmission_factor(chord[:, None], s, a), rtol=2e-3, atol=2e-4)


@pytest.mark.parametrize("n", [1, 2, 7, 32, 64])
def test_gauss_legendre_matches_numpy(n):
    x, w = np.polynomial.legendre.leggauss(n)
    mu, wt = M.gauss_legendre(n)
    assert np.abs(mu - 0.5 * (x + 1.0)).max() < 1e-14
    assert np.abs(wt - 0.5 * w).max() < 1e-14


@pytest.mark.parametrize("albedo", [0.3, 0.99, 0.999, 1.0 - 1e-6])
def test_h_nodes_solve_the_h_equation(albedo):
    """Newton's H at the nodes satisfies the discretised equation to rounding."""
    mu, wt, h = M._h_nodes(albedo)
    rhs = 1.0 / (np.sqrt(1.0 - albedo)
                 + 0.5 * albedo * (mu[None, :] * wt * h / (mu[:, None] + mu[None, :])).sum(1))
    assert np.abs(h / rhs - 1.0).max() < 1e-12
