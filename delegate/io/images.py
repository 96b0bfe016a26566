"""Frame output by file extension, as usdrecord picks its format: EXR (linear, every AOV,
provenance header: exr.py) or an 8-bit display image through OpenImageIO.

8-bit formats hold the beauty only, through usdrecord's default sRGB display transform:
``sRGB(clamp(rgb / α))`` with α kept for PNG/TIFF, over black for JPEG (docs/cli.md). An
unknown extension is an error (never EXR bytes in a ``.png``); every writer is atomic."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..frame import Frame
from .atomic import atomic_write
from .preview import srgb_encode


@dataclass(frozen=True)
class ImageFormat:
    name: str
    suffixes: tuple[str, ...]
    alpha: bool = True
    eight_bit: bool = True


FORMATS = (
    ImageFormat("OpenEXR", (".exr",), eight_bit=False),
    ImageFormat("PNG", (".png",)),
    ImageFormat("JPEG", (".jpg", ".jpeg"), alpha=False),
    ImageFormat("TIFF", (".tif", ".tiff")),
)
JPEG_QUALITY = 95          # OIIO "CompressionQuality" for JPEG output


def image_format(path: str | os.PathLike) -> ImageFormat:
    """The format an output path names by its extension; OutputError otherwise."""
    suffix = Path(path).suffix.lower()
    for fmt in FORMATS:
        if suffix in fmt.suffixes:
            return fmt
    known = ", ".join(s for f in FORMATS for s in f.suffixes)
    what = f"unknown extension {suffix!r}" if suffix else "no file extension"
    raise OutputError(f"{path}: {what}; the format is chosen by extension ({known})")


def check_output(pattern: str | os.PathLike, aovs=("color",), folder: bool = True):
    """Fail before rendering: a known extension, AOVs the format holds and (``folder``)
    an existing output folder — the CLI's rule; the service creates folders per frame."""
    fmt = image_format(pattern)
    parent = Path(pattern).parent
    if folder and not parent.is_dir():
        raise OutputError(f"{pattern}: output folder {parent} does not exist")
    extra = [a for a in aovs if a != "color"]
    if fmt.eight_bit and extra:
        raise OutputError(f"{pattern}: {fmt.name} holds the color AOV only "
                          f"(asked for {', '.join(extra)}); write EXR for AOVs")


def display_pixels(rgba: np.ndarray, alpha: bool) -> np.ndarray:
    """Premultiplied linear RGBA (H,W,4) → display-referred values in [0,1] (see module
    doc): (H,W,4) unassociated with ``alpha``, else (H,W,3) over black."""
    rgb, a = rgba[..., :3].astype(np.float64), rgba[..., 3:4].astype(np.float64)
    if not alpha:
        return srgb_encode(rgb).astype(np.float32)
    straight = np.divide(rgb, a, out=np.zeros_like(rgb), where=a > 0)
    return np.concatenate([srgb_encode(straight), np.clip(a, 0, 1)], axis=-1).astype(np.float32)


def write_image(path: str | os.PathLike, frame: Frame, exr_type: str = "half",
                exr_compression: str = "zip") -> Path:
    """Write ``frame`` in the format its extension names (atomically)."""
    fmt = image_format(path)
    if not fmt.eight_bit:
        from .exr import write_exr
        return write_exr(path, frame, exr_type, exr_compression)
    check_output(path, tuple(frame.aovs), folder=False)
    pixels = np.ascontiguousarray(display_pixels(frame.aovs["color"], fmt.alpha))
    return atomic_write(path, lambda tmp: _write_oiio(tmp, pixels, fmt), fmt.name)


def _write_oiio(tmp: str, pixels: np.ndarray, fmt: ImageFormat):
    import OpenImageIO as oiio
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, "uint8")
    spec.attribute("oiio:ColorSpace", "sRGB")
    if fmt.alpha:
        spec.attribute("oiio:UnassociatedAlpha", 1)    # already unassociated: keep as is
    else:
        spec.attribute("CompressionQuality", JPEG_QUALITY)
    out = oiio.ImageOutput.create(tmp)
    if out is None or not out.open(tmp, spec):
        raise OutputError(f"{tmp}: {oiio.geterror() or 'cannot open for writing'}")
    ok = out.write_image(pixels)
    out.close()
    if not ok:
        raise OutputError(f"{tmp}: {out.geterror() or oiio.geterror()}")


def image_is_complete(path: str | os.PathLike, width: int, height: int) -> bool:
    """True when an 8-bit output parses with the expected size (service resume)."""
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        oiio.geterror()
        return False
    spec = inp.spec()
    inp.close()
    return (spec.width, spec.height) == (width, height)
