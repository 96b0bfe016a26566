"""Display previews of linear HDR frames: exposure, Reinhard-free clamp, sRGB encode,
written through OpenImageIO (PNG/JPEG) — for contact sheets, thumbnails and READMEs."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def to_display(rgb: np.ndarray, exposure: float = 0.0, background=(0.0, 0.0, 0.0),
               alpha: np.ndarray | None = None) -> np.ndarray:
    """Linear premultiplied RGB (H,W,3) → display-referred sRGB in [0,1]."""
    rgb = np.asarray(rgb, dtype=np.float32) * (2.0 ** exposure)
    if alpha is not None:
        rgb = rgb + np.asarray(background, np.float32) * (1.0 - alpha[..., None])
    return srgb_encode(rgb).astype(np.float32)


def write_preview(path: str | Path, rgb: np.ndarray, exposure: float = 0.0,
                  max_size: int | None = None) -> Path:
    import OpenImageIO as oiio  # here, not at import: record's EXR path never needs it
    img = np.ascontiguousarray(to_display(rgb[..., :3], exposure))
    h, w = img.shape[:2]
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 3, "float"))
    buf.set_pixels(oiio.ROI(), img)
    if max_size and max(w, h) > max_size:
        scale = max_size / max(w, h)
        buf = oiio.ImageBufAlgo.resize(buf, roi=oiio.ROI(0, max(1, int(w * scale)), 0,
                                                          max(1, int(h * scale)), 0, 1, 0, 3))
    path = Path(path)
    if not buf.write(str(path), "uint8"):
        raise OSError(f"{path}: {buf.geterror()}")
    return path

