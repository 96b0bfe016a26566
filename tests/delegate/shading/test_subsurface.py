"""subsurface_color / radius → σ (delegate/shading/subsurface.py)."""

import numpy as np
import pytest

from delegate.shading.subsurface import (
    medium_from_albedo,
    single_scattering_albedo,
    total_diffuse_reflectance,
)


def test_inversion_end_points_and_monotone():
    a = np.linspace(0, 1, 101)
    alpha = single_scattering_albedo(a)
    assert alpha[0] == pytest.approx(0.0, abs=1e-5) and alpha[-1] == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.diff(alpha) > 0)
    # the closed form evaluated by hand; a bright surface needs α′ close to 1 (diffusion)
    assert single_scattering_albedo(0.8) == pytest.approx(0.99059, abs=1e-4)
    assert single_scattering_albedo(0.5) == pytest.approx(0.91171, abs=1e-4)


def test_forward_and_inverse_round_trip():
    a = np.array([0.05, 0.2, 0.5, 0.8, 0.95])
    assert total_diffuse_reflectance(single_scattering_albedo(a)) == pytest.approx(a, abs=1e-9)


def test_mean_free_path_sets_sigma_t_and_albedo_splits_it():
    s, a = medium_from_albedo((0.8, 0.5, 0.2), (1.0, 0.5, 0.25))
    assert s + a == pytest.approx((1.0, 2.0, 4.0))
    assert s / (s + a) == pytest.approx(single_scattering_albedo([0.8, 0.5, 0.2]))


def test_anisotropy_keeps_the_reduced_albedo_and_the_mean_free_path():
    s0, a0 = medium_from_albedo(0.7, 2.0)
    s, a = medium_from_albedo(0.7, 2.0, anisotropy=0.6)
    assert s / (s + a) == pytest.approx(s0 / (s0 + a0))                # similarity: α′ kept
    # σ_t = σ_s + σ_a = 1/ℓ of the real (anisotropic) medium: σ_s = σs′/(1−g)
    assert s / (1 - 0.6) + a == pytest.approx(np.full(3, 0.5))


def test_degenerate_inputs_stay_finite():
    s, a = medium_from_albedo((0.0, 1.0, 2.0), (0.0, 1e9, -1.0))
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(a)) and np.all(s >= 0) and np.all(a >= 0)
