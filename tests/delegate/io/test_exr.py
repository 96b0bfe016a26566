"""EXR writer: round trip through OpenImageIO (pixels, channels, metadata), atomicity."""

import json
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from delegate.errors import OutputError
from delegate.frame import Frame
from delegate.io.exr import expected_channels, exr_is_complete, read_exr, write_exr


def make_frame(h=6, w=5):
    rng = np.random.default_rng(3)
    world_to_cam = np.arange(16, dtype=np.float64).reshape(4, 4)
    return Frame(w, h, {
        "color": rng.random((h, w, 4), dtype=np.float32),
        "translucency": rng.random((h, w, 3), dtype=np.float32),
        "depth": rng.random((h, w, 1), dtype=np.float32),
        "primId": np.arange(h * w, dtype=np.float32).reshape(h, w, 1),
    }, {"worldToCamera": world_to_cam, "timeCode": 12.5, "hdjade:stage": "/a/b.usda",
        "hdjade:settings": {"cubeFaceSize": 64}})


def test_round_trip_through_openimageio(tmp_path):
    frame = make_frame()
    path = write_exr(tmp_path / "f.exr", frame, "half")
    buf = oiio.ImageBuf(str(path))
    spec = buf.spec()
    assert (spec.width, spec.height) == (5, 6)
    names = list(spec.channelnames)
    assert set(names) == {"R", "G", "B", "A", "translucency.R", "translucency.G",
                          "translucency.B", "depth.Z", "primId.Z"}
    pixels = buf.get_pixels(oiio.FLOAT)
    rgba = np.stack([pixels[..., names.index(c)] for c in "RGBA"], axis=-1)
    np.testing.assert_allclose(rgba, frame["color"], rtol=1e-3, atol=1e-3)  # half
    np.testing.assert_array_equal(pixels[..., names.index("primId.Z")], frame["primId"][..., 0])
    np.testing.assert_array_equal(pixels[..., names.index("depth.Z")], frame["depth"][..., 0])
    # EXR's worldToCamera is an Imath (row-vector) matrix: the transpose of ours
    w2c = np.array(spec.getattribute("worldToCamera")).reshape(4, 4)
    np.testing.assert_array_equal(w2c, frame.metadata["worldToCamera"].T)
    assert spec.getattribute("timeCode") == pytest.approx(12.5)
    assert spec.getattribute("hdjade:stage") == "/a/b.usda"
    assert json.loads(spec.getattribute("hdjade:settings")) == {"cubeFaceSize": 64}


def test_float_type_and_completeness_check(tmp_path):
    frame = make_frame()
    path = write_exr(tmp_path / "f.exr", frame, "float", "none")
    channels, _header = read_exr(path)
    np.testing.assert_array_equal(channels["R"], frame["color"][..., 0])
    aovs = ("color", "translucency", "depth", "primId")
    assert exr_is_complete(path, 5, 6, expected_channels(aovs))
    assert not exr_is_complete(path, 5, 7, expected_channels(aovs))
    assert not exr_is_complete(path, 5, 6, expected_channels(("color", "normal")))


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    import OpenEXR
    frame = make_frame()
    class Boom:
        def __init__(self, *a, **k):
            pass
        def __enter__(self):
            return self
        def __exit__(self, *e):
            return False
        def write(self, p):
            Path(p).write_bytes(b"partial")
            raise RuntimeError("disk full")
    monkeypatch.setattr(OpenEXR, "File", Boom)
    with pytest.raises(OutputError, match="f.exr"):
        write_exr(tmp_path / "f.exr", frame)
    assert os.listdir(tmp_path) == []


def test_missing_output_folder_is_a_clear_error(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_exr(tmp_path / "nope" / "f.exr", make_frame())


def test_written_frames_have_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_exr(tmp_path / "f.exr", make_frame())
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644
