"""The Python API (``delegate/api.py``): several StageRenderers in one process.

Each StageRenderer owns a GL context; moderngl sends every call to the context made current
last, so before ``make_current`` a second renderer's context received the first one's draws
(``malloc(): invalid size`` after a light edit, or a wrong image)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux

import delegate as hdjade
from delegate.settings import RenderSettings

pytestmark = pytest.mark.gl
DEMO = Path(__file__).resolve().parents[2] / "scenes" / "demo.usda"
SIZE = 48


def _stage() -> Usd.Stage:
    source = Sdf.Layer.FindOrOpen(str(DEMO))
    stage = Usd.Stage.CreateInMemory()
    stage.GetRootLayer().TransferContent(source)
    return stage


def _edit_light(stage: Usd.Stage, step: int) -> None:
    """Step 0: as authored. Later steps: brighter and turned (a shadow, cube and SH rerun)."""
    if step == 0:
        return
    light = UsdLux.DistantLight(stage.GetPrimAtPath("/World/back_light"))
    light.GetIntensityAttr().Set(1.0 + step)
    xf = UsdGeom.Xformable(light.GetPrim())
    turn = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), 15.0 * step))
    op = xf.GetOrderedXformOps()[0]
    op.Set(turn * op.Get())


def _settings(samples: int) -> RenderSettings:
    return RenderSettings(width=SIZE, height=SIZE, pixel_samples=samples, shadow_map_size=256,
                          cube_face_size=16)


def _fresh(samples: int, step: int) -> np.ndarray:
    stage = _stage()
    for s in range(step + 1):
        _edit_light(stage, s)
    with hdjade.StageRenderer(stage, "/World/main_cam", _settings(samples)) as r:
        return r.render(1).aovs["color"]


def test_two_renderers_with_different_settings_through_light_edits_equal_fresh_ones():
    stages = {1: _stage(), 2: _stage()}
    got = {}
    first = hdjade.StageRenderer(stages[1], "/World/main_cam", _settings(1))
    got[1, 0] = first.render(1).aovs["color"]
    # Created after the first one rendered: its context becomes current and its object
    # names diverge from the first context's.
    second = hdjade.StageRenderer(stages[2], "/World/main_cam", _settings(2))
    try:
        got[2, 0] = second.render(1).aovs["color"]
        for step in (1, 2):
            for samples, r in ((1, first), (2, second)):
                _edit_light(stages[samples], step)
                got[samples, step] = r.render(1).aovs["color"]
    finally:
        first.close()
        second.close()
    for (samples, step), image in sorted(got.items()):
        want = _fresh(samples, step)
        assert image.shape == want.shape == (SIZE, SIZE, 4)
        np.testing.assert_allclose(image, want, atol=1e-6, err_msg=f"{samples} spp, edit {step}")
    # The edits changed the image (the comparison above is not of two unlit frames).
    assert np.abs(got[1, 2] - got[1, 0]).max() > 0.01
    assert np.abs(got[1, 0] - got[2, 0]).max() > 1e-4  # and the settings differ


def test_all_lists_exactly_the_lazy_exports():
    assert set(hdjade.__all__) == {"__version__", *hdjade._EXPORTS}
    for name in hdjade.__all__:
        assert getattr(hdjade, name) is not None, name
