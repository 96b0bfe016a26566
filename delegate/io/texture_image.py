"""Texture files → linear float RGBA arrays (GL-free), through OpenImageIO.

PNG, JPEG, EXR, TIFF (whatever OIIO reads). Package paths (``pkg.usdz[tex.png]``, as
Ar resolves assets inside a USDZ) are read through ``Ar``: the asset's bytes are written
once to a cache file with the same extension and decoded from there (OIIO cannot open
a path inside a zip).

Colour: ``sRGB`` decodes the RGB channels with the sRGB curve (alpha stays linear);
``raw`` keeps values; ``auto`` = sRGB for 8-bit images with 3 or 4 channels, else raw.
One or two channels expand to (g, g, g, a). Rows are flipped so row 0 is the bottom
(v = 0, GL's convention). Images larger than ``max_size`` are box-downsampled.
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

import numpy as np

from .file_kind import special_file

log = logging.getLogger(__name__)

SRGB_LINEAR_KNEE = 0.04045     # sRGB-encoded value below which the curve is linear
EIGHT_BIT_TYPES = ("uint8", "int8")


class TextureReadError(Exception):
    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: {reason}")
        self.path = path


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= SRGB_LINEAR_KNEE, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def local_file(path: str) -> str:
    """A file OIIO can open for ``path``: itself, or a cached copy of a package asset."""
    if not path.endswith("]") or "[" not in path:
        return path
    from pxr import Ar
    asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(path))
    if asset is None:
        raise TextureReadError(path, "package asset cannot be opened")
    data = bytes(asset.GetBuffer())
    inner = path[path.rindex("[") + 1:-1]
    import hashlib
    digest = hashlib.sha1(path.encode() + data[:4096]).hexdigest()[:16]
    cache = Path(tempfile.gettempdir()) / "hdjade-package-textures"
    cache.mkdir(exist_ok=True)
    out = cache / f"{digest}{Path(inner).suffix}"
    if not out.exists():
        tmp = out.with_suffix(out.suffix + f".{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, out)
    return str(out)


def read_texture_image(path: str, color_space: str = "auto",
                       max_size: int | None = None) -> np.ndarray:
    """(H, W, 4) float32 linear RGBA, row 0 = bottom. Raises TextureReadError (also for a
    FIFO, a device or a socket, refused before it is opened)."""
    import OpenImageIO as oiio
    what = special_file(path)
    if what is not None:
        raise TextureReadError(path, f"is {what}, not a regular file; not opened")
    buf = oiio.ImageBuf(local_file(path))
    if buf.has_error:
        message = buf.geterror()           # reading the error clears it: read it once
        raise TextureReadError(path, message.splitlines()[0] if message.strip() else
                               "unreadable")
    spec = buf.spec()
    pixels = np.asarray(buf.get_pixels(oiio.FLOAT), np.float32)
    if pixels.ndim != 3 or pixels.size == 0:
        raise TextureReadError(path, "no pixels")
    rgba = _to_rgba(pixels)
    eight_bit = str(spec.format) in EIGHT_BIT_TYPES
    if color_space == "sRGB" or (color_space == "auto" and eight_bit and pixels.shape[2] >= 3):
        rgba[..., :3] = srgb_to_linear(rgba[..., :3])
    rgba = _downsample(rgba, max_size)
    return np.ascontiguousarray(rgba[::-1])


def _to_rgba(pixels: np.ndarray) -> np.ndarray:
    h, w, c = pixels.shape
    out = np.ones((h, w, 4), np.float32)
    if c >= 3:
        out[..., :min(c, 4)] = pixels[..., :4]
    else:
        out[..., :3] = pixels[..., :1]
        if c == 2:
            out[..., 3] = pixels[..., 1]
    return out


def _downsample(rgba: np.ndarray, max_size: int | None) -> np.ndarray:
    while max_size and max(rgba.shape[:2]) > max_size and min(rgba.shape[:2]) >= 2:
        h, w = (rgba.shape[0] // 2) * 2, (rgba.shape[1] // 2) * 2
        rgba = rgba[:h, :w].reshape(h // 2, 2, w // 2, 2, 4).mean(axis=(1, 3))
    return rgba
