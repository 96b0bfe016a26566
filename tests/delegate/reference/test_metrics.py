import numpy as np
import pytest

from delegate.reference import metrics as M
from tests.conftest import require_module


def test_relmse_rmse_bias_on_known_images():
    r = np.full((8, 8, 3), 1.0)
    x = r * 1.1
    assert M.relmse(x, r) == pytest.approx(0.01 / 1.01)
    assert M.rmse(x, r) == pytest.approx(0.1)
    assert M.mean_ratio(x, r) == pytest.approx([1.1] * 3)
    assert M.relmse(r, r) == 0.0


def test_regions_split_silhouette_and_backlit():
    cov = np.zeros((12, 12))
    cov[2:10, 2:10] = 1.0
    normal = np.zeros((12, 12, 3))
    normal[..., 2] = 1.0
    normal[:, :6, 2] = -1.0
    m = M.regions(cov, normal, [0, 0, 1])
    assert m["object"].sum() == 64 and m["interior"].sum() == 16
    assert (m["silhouette"] | m["interior"]).sum() == 64
    assert m["backlit"].sum() == 8 and m["frontlit"].sum() == 8


def test_flip_is_zero_for_equal_images_and_grows_with_error():
    require_module("flip_evaluator")
    r = np.random.default_rng(1).random((16, 16, 3)).astype(np.float32)
    assert M.flip_map(r, r).max() == pytest.approx(0.0, abs=1e-6)
    assert M.flip_map(r * 2, r).mean() > M.flip_map(r * 1.1, r).mean()


def test_binned_relmse_matches_a_loop():
    rng = np.random.default_rng(3)
    x, r = rng.random((16, 24, 3)) * 2, rng.random((16, 24, 3))
    bx, br = np.zeros((2, 3, 3)), np.zeros((2, 3, 3))
    for i in range(2):
        for j in range(3):
            bx[i, j] = x[8 * i:8 * i + 8, 8 * j:8 * j + 8].mean(axis=(0, 1))
            br[i, j] = r[8 * i:8 * i + 8, 8 * j:8 * j + 8].mean(axis=(0, 1))
    np.testing.assert_allclose(M.binned(x), bx)
    expected = np.mean((bx - br) ** 2 / (br ** 2 + M.RELMSE_EPSILON))
    assert M.binned_relmse(x, r) == pytest.approx(expected, rel=1e-12)
    assert M.binned(rng.random((20, 17, 3))).shape == (2, 2, 3)   # partial blocks cropped
