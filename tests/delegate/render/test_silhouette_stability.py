"""Stability where methods break: the shipped demo scanned for isolated outliers at
three resolutions. A speck is a pixel below 0.6× (or above 1.6×) the median of its 3×3
neighbourhood where that neighbourhood is one prim, fully covered and smooth (normals
within ~20°): geometric edges, contacts and creases are excluded, so what remains is an
artifact of the shading (shadow-map stair notches, capture texels), not of the scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from delegate.api import render

DEMO = Path(__file__).resolve().parents[3] / "scenes" / "demo.usda"
SPECKS_PER_MEGAPIXEL = 35        # point-sampled 3×3 PCF gave 69 at 960 px, 68 at 1440 px


def _around(x):
    pad = np.pad(x, ((1, 1), (1, 1)) + ((0, 0),) * (x.ndim - 2), mode="edge")
    return np.stack([pad[dy:dy + x.shape[0], dx:dx + x.shape[1]]
                     for dy in range(3) for dx in range(3)])


def specks(frame) -> tuple[int, int]:
    """(dark, bright) outliers of the colour in smooth one-prim neighbourhoods."""
    prim = frame["primId"][..., 0] if frame["primId"].ndim == 3 else frame["primId"]
    normal = frame["normal"][..., :3].astype(float)
    alpha = frame["color"][..., 3]
    interior = (_around(prim) == prim[None]).all(0) & (_around(alpha) > 0.999).all(0)
    smooth = ((_around(normal) * normal[None]).sum(-1) > 0.94).all(0)
    luma = frame["color"][..., :3].astype(float).mean(-1)
    median = np.median(_around(luma), 0)
    judged = interior & smooth & (median > 0.02)
    return int((judged & (luma < 0.6 * median)).sum()), int((judged & (luma > 1.6 * median)).sum())


def test_numpy_speck_scan_finds_a_planted_speck():
    h = w = 12
    frame = {"primId": np.zeros((h, w), np.float32), "normal": np.tile([0, 0, 1.0], (h, w, 1)),
             "color": np.ones((h, w, 4), np.float32) * 0.5}
    frame["color"][..., 3] = 1.0
    assert specks(frame) == (0, 0)
    frame["color"][5, 5, :3] = 0.1
    frame["color"][2, 8, :3] = 0.95
    assert specks(frame) == (1, 1)
    frame["primId"][5, 6] = 1.0                 # beside another prim: an edge, not judged
    assert specks(frame)[0] == 0


@pytest.mark.gl
@pytest.mark.parametrize("width", [480, 960, 1440])
def test_demo_has_no_speckled_silhouettes_at_any_resolution(width):
    frame = render(str(DEMO), width=width, aovs=("color", "normal", "primId"))
    dark, bright = specks(frame)
    megapixels = frame["color"].shape[0] * frame["color"].shape[1] / 1e6
    assert (dark + bright) / megapixels <= SPECKS_PER_MEGAPIXEL, (width, dark, bright)
