"""Thumbnails of finished frames for the monitor: EXR → tone-mapped sRGB PNG (OpenImageIO).

Tone mapping: exposure 0, Reinhard ``c / (1 + c)`` per channel on the premultiplied beauty,
then the sRGB transfer curve; alpha composites over the page's dark grey. The PNG is cached
under ``<data_dir>/thumbs`` keyed by the EXR's path, size and mtime.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

MAX_SIDE = 160          # pixels, the longer side of a thumbnail
BACKGROUND = 0.08       # linear grey the alpha composites over (the monitor's background)


def thumbnail(exr_path: str, cache_dir: Path) -> Path | None:
    """Path of the PNG for ``exr_path``, made when missing; None when the EXR is unreadable."""
    try:
        st = os.stat(exr_path)
    except OSError:
        return None
    key = hashlib.sha1(f"{exr_path}:{st.st_size}:{st.st_mtime_ns}".encode()).hexdigest()[:20]
    png = cache_dir / f"{key}.png"
    if png.exists():
        return png
    rgb = _read_rgb(exr_path)
    if rgb is None:
        return None
    cache_dir.mkdir(parents=True, exist_ok=True)
    tmp = png.with_suffix(f".{os.getpid()}.tmp.png")
    if not _write_png(tmp, _tone_map(rgb)):
        return None
    os.replace(tmp, png)
    return png


def _read_rgb(path: str) -> np.ndarray | None:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(path)
    if buf.has_error:
        return None
    spec = buf.spec()
    names = list(spec.channelnames)
    pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None or pixels.size == 0:
        return None
    pixels = pixels.reshape(spec.height, spec.width, spec.nchannels)
    pick = [names.index(c) for c in ("R", "G", "B") if c in names]
    if len(pick) < 3:
        pick = [0, 0, 0]
    rgb = pixels[:, :, pick]
    if "A" in names:
        alpha = pixels[:, :, names.index("A"):names.index("A") + 1]
        rgb = rgb + BACKGROUND * (1.0 - np.clip(alpha, 0.0, 1.0))
    return np.nan_to_num(rgb, nan=0.0, posinf=1e4, neginf=0.0)


def _tone_map(rgb: np.ndarray) -> np.ndarray:
    c = np.maximum(rgb, 0.0)
    c = c / (1.0 + c)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)
    return np.clip(srgb * 255.0 + 0.5, 0, 255).astype(np.uint8)


def _write_png(path: Path, rgb8: np.ndarray) -> bool:
    import OpenImageIO as oiio

    h, w = rgb8.shape[:2]
    src = oiio.ImageBuf(oiio.ImageSpec(w, h, 3, oiio.UINT8))
    src.set_pixels(oiio.ROI(0, w, 0, h), np.ascontiguousarray(rgb8))
    scale = min(1.0, MAX_SIDE / max(w, h))
    if scale < 1.0:
        tw, th = max(1, round(w * scale)), max(1, round(h * scale))
        src = oiio.ImageBufAlgo.resize(src, roi=oiio.ROI(0, tw, 0, th))
    return bool(src.write(str(path), oiio.UINT8))
