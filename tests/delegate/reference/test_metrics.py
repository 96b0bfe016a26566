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
