"""glsl/include/half_rounding.glsl against its numpy twin, float32 → float16 (ties to even)."""

import numpy as np


def test_round_to_half_matches_numpy(glsl_eval):
    rng = np.random.default_rng(7)
    one_ulp = 2.0 ** -10
    special = [0.0, -0.0, 1.0, 1.0 + one_ulp / 2, 1.0 + 1.5 * one_ulp,   # ties → even
               1.0 + one_ulp / 2 + 2.0 ** -20, 65504.0, 65519.0, 65520.0, -70000.0,
               2.0 ** -14, 2.0 ** -15 + 2.0 ** -26, 3 * 2.0 ** -25, 2.0 ** -26, -1e-30, 1e30]
    values = np.concatenate([special, rng.normal(size=2000) * 10.0 ** rng.uniform(-8, 5, 2000)])
    values = np.pad(values, (0, -len(values) % 4)).astype(np.float32)
    got = glsl_eval("round_to_half", values.reshape(-1, 1, 4)).reshape(-1).astype(np.float32)
    with np.errstate(over="ignore"):                      # 65520 and up: inf, as numpy says
        expected = values.astype(np.float16).astype(np.float32)
    np.testing.assert_array_equal(got, expected)
