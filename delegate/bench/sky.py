"""The look-dev suite's HDRI, written by our own code (no downloaded image): a lat-long
sky in the UsdLux/OpenEXR convention (``shading/dome.py``) — a horizon-to-zenith blue
gradient, a darker warm ground and a small bright sun disk along the image centre (the
dome's +Z) at ``SUN_ELEVATION``, so a DomeLight's rotation about +Y is the sun's azimuth.

``python -m delegate.bench.sky`` (or :func:`sky_path`) writes ``scenes/looks/sky.exr``;
the file is committed and a test checks it equals :func:`sky_latlong` to half precision.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..shading.dome import latlong_direction

SKY_WIDTH, SKY_HEIGHT = 512, 256               # texels (0.7° each)
SUN_ELEVATION = 35.0                           # degrees above the horizon
SUN_RADIUS = 3.0                               # degrees (angular radius: ~4 texels)
SUN_IRRADIANCE = 2.0                           # W/m² on a surface facing the sun
ZENITH = np.array([0.20, 0.38, 0.80])          # sky radiance straight up, W/(m²·sr)
HORIZON = np.array([0.55, 0.62, 0.70])         # sky radiance at the horizon
GROUND = np.array([0.10, 0.085, 0.07])         # radiance below the horizon
HORIZON_BLEND = 0.02                           # sin(elevation) over which ground meets sky
SKY_FILE = Path(__file__).resolve().parents[2] / "scenes" / "looks" / "sky.exr"


def sun_direction() -> np.ndarray:
    """Unit direction of the sun's centre in the dome's frame."""
    e = np.radians(SUN_ELEVATION)
    return np.array([0.0, np.sin(e), np.cos(e)])


def sky_latlong(width: int = SKY_WIDTH, height: int = SKY_HEIGHT) -> np.ndarray:
    """(height, width, 3) float32 radiance, rows top first, texel centres at
    ((i + ½)/w, (j + ½)/h) as our reader samples them. The sun disk's radiance is set so
    its texels deliver ``SUN_IRRADIANCE`` to a surface facing it (Σ L cos Δω)."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    d = latlong_direction(u[None, :], v[:, None])
    up = d[..., 1:2]
    t = np.sqrt(np.clip(up, 0.0, 1.0))                       # fast near the horizon
    sky = HORIZON + (ZENITH - HORIZON) * t
    blend = np.clip(up / HORIZON_BLEND + 0.5, 0.0, 1.0)
    image = GROUND + (sky - GROUND) * blend
    cos = d @ sun_direction()
    inside = cos >= np.cos(np.radians(SUN_RADIUS))
    lat_edges = 0.5 * np.pi - np.pi * np.arange(height + 1) / height
    solid = (2.0 * np.pi / width) * (np.sin(lat_edges[:-1]) - np.sin(lat_edges[1:]))
    received = float((cos * solid[:, None])[inside].sum())
    image[inside] = SUN_IRRADIANCE / received
    return image.astype(np.float32)


def write_sky(path: Path = SKY_FILE) -> Path:
    """Write :func:`sky_latlong` as a half-float EXR (RGB + A = 1) at ``path``."""
    from ..frame import Frame
    from ..io.exr import write_exr
    rgb = sky_latlong()
    h, w = rgb.shape[:2]
    color = np.concatenate([rgb, np.ones((h, w, 1), np.float32)], axis=-1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, Frame(w, h, {"color": color}, {"hdjade:generator": "delegate.bench.sky"}),
              pixel_type="half", compression="zip")
    return path


def sky_path() -> Path:
    """The committed sky (written if absent)."""
    return SKY_FILE if SKY_FILE.is_file() else write_sky(SKY_FILE)


if __name__ == "__main__":
    print(write_sky())
