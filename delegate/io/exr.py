"""EXR output through OpenEXR: beauty in ``R G B A``, other AOVs as ``<aov>.R/G/B`` or
``<aov>.Z`` layers, half by default (ids and depth always float), ZIP by default,
provenance in the header, written atomically (temp file in the same folder, fsync,
``os.replace``) so a reader never sees a partial frame.

Header matrices (``worldToCamera``, ``worldToNDC``) follow the EXR standard attribute
convention: Imath row-vector M44f, i.e. the transpose of our column-vector matrices.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import OpenEXR

from ..errors import OutputError
from ..frame import Frame
from .atomic import atomic_write

_COMPRESSION = {
    "none": OpenEXR.NO_COMPRESSION, "zip": OpenEXR.ZIP_COMPRESSION,
    "zips": OpenEXR.ZIPS_COMPRESSION, "piz": OpenEXR.PIZ_COMPRESSION,
    "rle": OpenEXR.RLE_COMPRESSION, "dwaa": OpenEXR.DWAA_COMPRESSION,
}
_ALWAYS_FLOAT = {"depth", "primId", "instanceId", "thickness"}
_RGB = ("R", "G", "B")
_RGBA = ("R", "G", "B", "A")


def exr_channels(frame: Frame, pixel_type: str = "half") -> dict[str, np.ndarray]:
    """Frame AOVs → EXR channel dict (names as written, row 0 = top)."""
    half = pixel_type == "half"
    out: dict[str, np.ndarray] = {}
    for name, arr in frame.aovs.items():
        dtype = np.float32 if (name in _ALWAYS_FLOAT or not half) else np.float16
        if name == "color":
            for i, c in enumerate(_RGBA[: arr.shape[2]]):
                out[c] = np.ascontiguousarray(arr[:, :, i], dtype=dtype)
        elif arr.shape[2] == 1:
            out[f"{name}.Z"] = np.ascontiguousarray(arr[:, :, 0], dtype=dtype)
        else:
            for i, c in enumerate(_RGBA[: arr.shape[2]]):
                out[f"{name}.{c}"] = np.ascontiguousarray(arr[:, :, i], dtype=dtype)
    return out


def _header_value(v):
    if isinstance(v, np.ndarray) and v.shape == (4, 4):
        return np.ascontiguousarray(v.T, dtype=np.float32)  # column-vector → Imath row-vector
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True, default=str)
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float, str)):
        return v
    return str(v)


def exr_file(frame: Frame, pixel_type: str = "half", compression: str = "zip") -> OpenEXR.File:
    """The frame as an ``OpenEXR.File`` (header with provenance + channels), not yet
    written: ``write_exr`` writes it atomically; the service writes it to a file it opened
    itself (``service/outputs.py``)."""
    header = {"compression": _COMPRESSION[compression], "type": OpenEXR.scanlineimage}
    header.update(exr_header(frame.metadata))
    return OpenEXR.File(header, exr_channels(frame, pixel_type))


def write_exr(path: str | os.PathLike, frame: Frame, pixel_type: str = "half",
              compression: str = "zip") -> Path:
    """Write atomically; on any failure no file (partial or temp) is left at ``path``."""
    def write(tmp):
        with exr_file(frame, pixel_type, compression) as f:
            f.write(tmp)
    return atomic_write(path, write, "EXR")


def exr_header(metadata: dict) -> dict:
    """Frame metadata → EXR header attribute values (matrices Imath row-vector)."""
    return {k: _header_value(v) for k, v in metadata.items()}


def read_exr(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict]:
    """(channels as float32 arrays keyed by EXR channel name, header dict)."""
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            channels = {k: np.asarray(v.pixels, dtype=np.float32) for k, v in f.channels().items()}
            return channels, dict(f.header())
    except Exception as e:
        raise OutputError(f"{path}: cannot read EXR: {e}") from e


def exr_is_complete(path: str | os.PathLike, width: int, height: int,
                    channels: set[str] | None = None) -> bool:
    """True when ``path`` parses with the expected size and (if given) channel names."""
    try:
        chans, _ = read_exr(path)
    except OutputError:
        return False
    if not chans:
        return False
    shape_ok = all(a.shape == (height, width) for a in chans.values())
    return shape_ok and (channels is None or channels <= set(chans))


def expected_channels(aovs) -> set[str]:
    names: set[str] = set()
    from ..frame import AOV_CHANNELS
    for a in aovs:
        n = AOV_CHANNELS[a]
        if a == "color":
            names |= set(_RGBA)
        elif n == 1:
            names.add(f"{a}.Z")
        else:
            names |= {f"{a}.{c}" for c in _RGB}
    return names
