"""Streamed EXR output (bands → scanlines) against the whole-frame writer."""

import numpy as np

from delegate.frame import AOV_CHANNELS
from delegate.io.exr import read_exr, write_exr
from delegate.io.exr_stream import write_exr_bands
from tests.delegate.render.snapshots import perspective_camera
from tests.delegate.render.test_tiling import scene

AOVS = ("color", "depth", "normal", "primId")


def stored_types(path):
    import OpenEXR
    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {k: v.pixels.dtype for k, v in f.channels().items()}


def test_streamed_file_has_the_whole_frame_writers_pixels_and_header(renderer_factory, tmp_path):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    r = renderer_factory(width=64, height=48, tile_size=20, shadow_map_size=256)
    write_exr(tmp_path / "whole.exr", r.render(scene(), cam, aovs=AOVS, half=True))
    banded = r.render_bands(scene(), cam, aovs=AOVS, half=True)
    write_exr_bands(tmp_path / "bands.exr", banded, {a: AOV_CHANNELS[a] for a in AOVS})
    whole, wh = read_exr(tmp_path / "whole.exr")
    bands, bh = read_exr(tmp_path / "bands.exr")
    assert sorted(whole) == sorted(bands) and len(whole) == 4 + 1 + 3 + 1
    for name in whole:
        np.testing.assert_array_equal(bands[name], whole[name], err_msg=name)
    types = stored_types(tmp_path / "bands.exr")
    assert types == stored_types(tmp_path / "whole.exr")
    assert types["R"] == np.float16 and types["depth.Z"] == np.float32
    for key in ("worldToCamera", "worldToNDC"):
        np.testing.assert_array_equal(np.asarray(bh[key]), np.asarray(wh[key]))
    for key in ("hdjade:stage", "hdjade:camera", "hdjade:settings", "hdjade:version"):
        assert bh[key] == wh[key], key
    assert bh["hdjade:timeCode"] == wh["timeCode"] == 0.0
    assert bh["compression"] == wh["compression"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bands.exr", "whole.exr"]  # no temp
