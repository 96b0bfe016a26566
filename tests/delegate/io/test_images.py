"""Output formats by extension (delegate/io/images.py): 8-bit PNG/JPEG/TIFF carry the
sRGB display transform of the same frame's linear EXR, within one 8-bit step."""

import numpy as np
import OpenImageIO as oiio
import pytest

from delegate.errors import OutputError
from delegate.frame import Frame
from delegate.io.exr import read_exr, write_exr
from delegate.io.images import check_output, display_pixels, image_format, write_image
from delegate.io.preview import srgb_encode

STEP = 1.0 / 255


def gradient_frame(w=40, h=24) -> Frame:
    """Premultiplied RGBA with values across [0, 1.5] (some clip) and partial alpha."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    alpha = np.clip(x / (w - 1) * 1.2, 0, 1)
    straight = np.stack([x / (w - 1) * 1.5, y / (h - 1), 0.5 + 0 * x], axis=-1)
    return Frame(w, h, {"color": np.concatenate([straight * alpha[..., None], alpha[..., None]],
                                                axis=-1).astype(np.float32)})


def read_raw(path) -> np.ndarray:
    """Stored 8-bit values in [0,1] (no alpha association on read)."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    pixels = inp.read_image(format="uint8")
    inp.close()
    return pixels.astype(np.float64) / 255.0


@pytest.mark.parametrize("suffix", [".png", ".tif"])
def test_8bit_with_alpha_equals_the_exr_display_transform(tmp_path, suffix):
    frame = gradient_frame()
    write_exr(tmp_path / "f.exr", frame, "float")
    write_image(tmp_path / f"f{suffix}", frame)
    channels, _ = read_exr(tmp_path / "f.exr")
    rgba = np.stack([channels[c] for c in "RGBA"], axis=-1)
    a = rgba[..., 3:]
    expected = np.concatenate([srgb_encode(np.divide(rgba[..., :3], a, out=np.zeros_like(
        rgba[..., :3]), where=a > 0)), a], axis=-1)
    stored = read_raw(tmp_path / f"f{suffix}")
    assert stored.shape == (24, 40, 4)
    assert np.abs(stored - expected).max() <= STEP / 2 + 1e-6      # rounding to 8 bits
    assert np.abs(stored[..., :3] - rgba[..., :3]).max() > 0.1      # really display-encoded


def test_jpeg_is_the_image_over_black(tmp_path):
    frame = gradient_frame()
    write_image(tmp_path / "f.jpg", frame)
    stored = read_raw(tmp_path / "f.jpg")
    expected = srgb_encode(frame.aovs["color"][..., :3])
    assert stored.shape == (24, 40, 3)
    assert np.abs(stored - expected).mean() <= 2 * STEP              # JPEG is lossy
    assert display_pixels(frame.aovs["color"], alpha=False) == pytest.approx(expected)


def test_format_by_extension_and_clear_errors(tmp_path):
    assert image_format("a.EXR").name == "OpenEXR" and image_format("a.jpeg").name == "JPEG"
    with pytest.raises(OutputError, match="no file extension"):
        image_format(tmp_path / "out")
    with pytest.raises(OutputError, match=r"unknown extension '\.bmp'"):
        check_output(tmp_path / "out.bmp")
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "missing" / "out.png")
    with pytest.raises(OutputError, match="color AOV only"):
        check_output(tmp_path / "out.png", ("color", "depth"))
    check_output(tmp_path / "out.exr", ("color", "depth"))


def test_a_failed_write_leaves_no_file(tmp_path, monkeypatch):
    from delegate.io import images

    def half_written(tmp, pixels, fmt):
        with open(tmp, "wb") as f:
            f.write(b"\x89PNG partial")
        raise OSError("disk full")
    monkeypatch.setattr(images, "_write_oiio", half_written)
    with pytest.raises(OutputError, match="disk full"):
        write_image(tmp_path / "f.png", gradient_frame())
    assert list(tmp_path.iterdir()) == []
