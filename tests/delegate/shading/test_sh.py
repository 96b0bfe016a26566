"""delegate/shading/sh.py and glsl/include/{cube_faces,sh}.glsl: atlas geometry, texel
solid angles, SH basis and irradiance, each GLSL function against its numpy twin."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.passes.sh_project import ShProjectPass
from delegate.shading import sh

from .shading_helpers import pack, random_unit

RTOL, ATOL = 1e-5, 1e-6


# --- cube faces and the atlas layout -------------------------------------------------

def test_face_directions_match_design_table():
    s, t = 0.3, -0.7
    expected = [(1, -t, -s), (-1, -t, s), (s, 1, t), (s, -1, -t), (s, -t, 1), (-s, -t, -1)]
    for face, e in enumerate(expected):
        np.testing.assert_allclose(sh.cube_face_direction(face, s, t), e)


def test_face_view_matrix_maps_directions_to_ndc_s_minus_t():
    rng = np.random.default_rng(0)
    s, t = rng.uniform(-1, 1, (2, 200))
    for face in range(sh.FACE_COUNT):
        m = sh.face_view_matrix(face)
        np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-15)
        assert np.linalg.det(m[:3, :3]) == pytest.approx(-1.0)  # mirrored: flip winding
        camera = sh.cube_face_direction(face, s, t) @ m[:3, :3].T
        assert np.all(camera[:, 2] < 0)  # in front of the camera (looking down −Z)
        ndc = camera[:, :2] / -camera[:, 2:3]  # 90° perspective: x/−z, y/−z
        np.testing.assert_allclose(ndc, np.stack([s, -t], axis=1), atol=1e-12)


def test_atlas_face_f_holds_directions_of_major_axis_f():
    d = sh.atlas_face_directions(4)
    axis = np.argmax(np.abs(d), axis=-1)
    sign = np.take_along_axis(d, axis[..., None], -1)[..., 0] < 0
    face = np.arange(sh.FACE_COUNT)[:, None, None]
    np.testing.assert_array_equal(axis, np.broadcast_to(face // 2, axis.shape))
    np.testing.assert_array_equal(sign, np.broadcast_to(face % 2 == 1, sign.shape))


def test_glsl_cube_face_direction_matches_numpy(glsl_eval):
    rng = np.random.default_rng(1)
    face = rng.integers(0, 6, 1000)
    s, t = rng.uniform(-1, 1, (2, 1000))
    out = glsl_eval("cube_face_direction", pack(face, s, t))[:, 0, :3]
    np.testing.assert_allclose(out, sh.cube_face_direction(face, s, t), rtol=RTOL, atol=ATOL)


# --- texel solid angles ------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 4, 64])
def test_texel_solid_angles_sum_to_four_pi(n):
    total = sh.FACE_COUNT * sh.texel_solid_angles(n).sum()
    assert total == pytest.approx(4 * np.pi, rel=1e-6)


def test_exact_solid_angle_beats_naive_against_fine_integral():
    n, sub = 4, 256  # midpoint rule on sub × sub points per texel
    fine = (np.arange(n * sub) + 0.5) / (n * sub) * 2 - 1
    y, x = np.meshgrid(fine, fine, indexing="ij")
    density = (2.0 / (n * sub)) ** 2 * (1 + x * x + y * y) ** -1.5
    integral = density.reshape(n, sub, n, sub).sum(axis=(1, 3))
    exact, naive = sh.texel_solid_angles(n), sh.naive_texel_solid_angles(n)
    assert np.abs(naive / integral - 1).max() > 0.035  # DESIGN: "4% off at N=4"
    assert np.abs(exact / integral - 1).max() < 1e-5
    assert np.all(np.abs(exact - integral) < np.abs(naive - integral))


def test_glsl_texel_solid_angle_matches_numpy(glsl_eval):
    for n in (1, 4, 16, 64):
        c = sh.texel_centres(n)
        v, u = np.meshgrid(c, c, indexing="ij")
        out = glsl_eval("texel_solid_angle", pack(u.ravel(), v.ravel(),
                                                  np.full(n * n, 1.0 / n)))[:, 0, 0]
        np.testing.assert_allclose(out, sh.texel_solid_angles(n).ravel(), rtol=1e-6)


# --- basis and irradiance ----------------------------------------------------------

def test_basis_is_orthonormal_under_texel_quadrature():
    n = 64
    y = sh.sh_basis(sh.atlas_face_directions(n))
    w = np.broadcast_to(sh.texel_solid_angles(n), y.shape[:3])
    gram = np.einsum("fji,fjik,fjil->kl", w, y, y)
    np.testing.assert_allclose(gram, np.eye(9), atol=2e-4)  # 6-digit DESIGN constants


def test_glsl_sh_basis_matches_numpy(glsl_eval):
    d = random_unit(np.random.default_rng(2), 1000)
    out = glsl_eval("sh_basis", pack(d))[:, :, :3].reshape(-1, 9)
    np.testing.assert_allclose(out, sh.sh_basis(d), rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("order", [1, 2])
def test_glsl_sh_irradiance_matches_numpy(glsl_eval, order):
    rng = np.random.default_rng(3)
    coeffs = rng.normal(size=(9, 3)) + np.array([3.0, 0, 0, 0, 0, 0, 0, 0, 0])[:, None]
    n = random_unit(rng, 1000)
    out = glsl_eval("sh_irradiance", pack(n), coefficients=coeffs, SH_ORDER=order)
    ref = sh.sh_irradiance(coeffs, n, order=order)
    assert np.any(ref == 0) and np.any(ref > 0)  # exercises the clamp
    np.testing.assert_allclose(out[:, 0, :3], ref, rtol=RTOL, atol=1e-5)


def test_constant_radiance_gives_pi(ctx, programs, glsl_eval):
    n_face = 8
    atlas = np.ones((n_face, 6 * n_face, 4), np.float32)
    normals = random_unit(np.random.default_rng(4), 100)
    numpy_coeffs = sh.project_cubemap_atlas(atlas, n_face)
    texture = ctx.texture((6 * n_face, n_face), 4, atlas.tobytes(), dtype="f4")
    project = ShProjectPass(ctx, programs)
    buffer = project.run(texture, n_face, 1)
    gpu_coeffs = project.read(buffer, 1)[0]
    for buf in (buffer, texture):
        buf.release()
    project.release()
    for coeffs in (numpy_coeffs, gpu_coeffs):
        np.testing.assert_allclose(sh.sh_irradiance(coeffs, normals), np.pi, atol=1e-4)
        glsl = glsl_eval("sh_irradiance", pack(normals), coefficients=coeffs)[:, 0, :3]
        np.testing.assert_allclose(glsl, np.pi, atol=1e-4)


def test_irradiance_equals_cosine_integration_of_band_limited_map():
    n_face = 32
    rng = np.random.default_rng(5)
    w1, w2 = random_unit(rng, 2)
    d = sh.atlas_face_directions(n_face)
    weights = np.array([[1.0, 0.6, 0.3], [0.8, -0.4, 0.2], [1.2, 0.5, -0.6]])  # a, b, c
    order2 = 0.5 * (3 * (d @ w2) ** 2 - 1)
    radiance = np.stack([a + b * (d @ w1) + c * order2 for a, b, c in weights], axis=-1)
    assert radiance.min() > 0
    atlas = radiance.transpose(1, 0, 2, 3).reshape(n_face, 6 * n_face, 3)
    coeffs = sh.project_cubemap_atlas(atlas, n_face)
    normals = random_unit(rng, 50)
    cosine = np.maximum(np.einsum("nc,fjic->nfji", normals, d), 0.0)
    brute = np.einsum("nfji,fjik,ji->nk", cosine, radiance, sh.texel_solid_angles(n_face))
    np.testing.assert_allclose(sh.sh_irradiance(coeffs, normals), brute, rtol=0.01)


def test_order_one_ignores_order_two_coefficients():
    rng = np.random.default_rng(6)
    coeffs = rng.normal(size=(9, 3)) + 5.0
    n = random_unit(rng, 20)
    changed = coeffs.copy()
    changed[4:] += 10
    np.testing.assert_array_equal(sh.sh_irradiance(changed, n, order=1),
                                  sh.sh_irradiance(coeffs, n, order=1))
    assert not np.allclose(sh.sh_irradiance(changed, n), sh.sh_irradiance(coeffs, n))
