"""Small helpers shared by the shading tests."""

from __future__ import annotations

import re

import numpy as np

from delegate.gl.shaders import glsl_root


def pack(*columns, width=4) -> np.ndarray:
    """Stack per-item columns (each (M,) or (M, k)) into (M, width) float32 rows."""
    cols = [np.asarray(c, float).reshape(len(c), -1) for c in columns]
    row = np.concatenate(cols, axis=1)
    return np.pad(row, ((0, 0), (0, width - row.shape[1]))).astype(np.float32)


def random_unit(rng, count) -> np.ndarray:
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def glsl_defines(include: str) -> dict[str, int]:
    """``#define NAME <int>`` lines of a GLSL include, for enum-parity checks."""
    text = (glsl_root() / include).read_text()
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"^#define\s+(\w+)\s+(-?\d+)\s*$", text, re.MULTILINE)}
