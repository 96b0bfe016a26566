"""EXR output of frames too big to hold whole: the bands of a ``BandedFrame`` are written
as scanlines as they come (OpenImageIO's ImageOutput: memory is one band). Channel names,
types, compression and the atomic rename are those of ``exr.write_exr``; so is the header,
with two differences OpenImageIO imposes: the USD time code goes to ``hdjade:timeCode``
(OIIO reserves ``timeCode`` for SMPTE time codes), and ``hdjade:renderTimeMs`` is the
time before the first band (the header precedes the pixels)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import OutputError
from .atomic import atomic_write
from .exr import _ALWAYS_FLOAT, _RGBA, exr_header

_RENAMED = {"timeCode": "hdjade:timeCode"}
CHUNK_VALUES = 4 * 2**20      # float32 values interleaved per write_scanlines call (16 MiB)
_OIIO_COMPRESSION = {"none": "none", "zip": "zip", "zips": "zips", "piz": "piz",
                     "rle": "rle", "dwaa": "dwaa"}


def channel_layout(aovs: dict[str, int]) -> list[tuple[str, str, int]]:
    """(EXR channel name, AOV, channel index) in ``exr_channels``' naming."""
    out = []
    for name, n in aovs.items():
        if name == "color":
            out += [(c, name, i) for i, c in enumerate(_RGBA[:n])]
        elif n == 1:
            out.append((f"{name}.Z", name, 0))
        else:
            out += [(f"{name}.{c}", name, i) for i, c in enumerate(_RGBA[:n])]
    return out


def write_exr_bands(path: str | os.PathLike, banded, aovs: dict[str, int],
                    pixel_type: str = "half", compression: str = "zip") -> Path:
    """Consume ``banded`` (a BandedFrame of the AOVs ``{name: channels}``) into ``path``."""
    import OpenImageIO as oiio
    layout = channel_layout(aovs)
    half = pixel_type == "half"
    spec = oiio.ImageSpec(banded.width, banded.height, len(layout), oiio.FLOAT)
    spec.channelnames = tuple(c for c, _, _ in layout)
    spec.channelformats = tuple(oiio.FLOAT if (a in _ALWAYS_FLOAT or not half) else oiio.HALF
                                for _, a, _ in layout)
    spec.attribute("compression", _OIIO_COMPRESSION[compression])
    for key, value in exr_header(banded.metadata).items():
        _attribute(spec, _RENAMED.get(key, key), value)

    def write(tmp: str):
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"{path}: {oiio.geterror() or 'cannot open for writing'}")
        try:
            rows = max(1, CHUNK_VALUES // (banded.width * len(layout)))
            for band in banded:
                for y in range(band.y0, band.y1, rows):
                    y1 = min(y + rows, band.y1)
                    pixels = np.empty((y1 - y, banded.width, len(layout)), np.float32)
                    for k, (_, aov, i) in enumerate(layout):
                        pixels[:, :, k] = band.aovs[aov][y - band.y0:y1 - band.y0, :, i]
                    if not out.write_scanlines(y, y1, 0, pixels):
                        raise OutputError(f"{path}: {out.geterror()}")
        finally:
            out.close()
    return atomic_write(path, write, "EXR")


def _attribute(spec, key: str, value):
    if isinstance(value, np.ndarray) and value.shape == (4, 4):
        spec.attribute(key, "matrix", tuple(float(x) for x in value.ravel()))
    elif isinstance(value, (bool, int, np.integer)):
        spec.attribute(key, int(value))
    elif isinstance(value, (float, np.floating)):
        spec.attribute(key, float(value))
    else:
        spec.attribute(key, str(value))
