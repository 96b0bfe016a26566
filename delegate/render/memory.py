"""How much memory a frame needs, and the tile shape that keeps it bounded (GL-free
apart from reading the driver's limits).

A frame of W × H pixels at S×S samples needs, besides the process itself:
  * one tile's supersampled targets: tile_w·tile_h·S²·bytes_per_sample ≤ TARGET_BUDGET_BYTES;
  * its resolved pixels: the whole frame (W·H·Σ channel bytes) up to FRAME_BUDGET_BYTES, or,
    above it, two bands of one tile row (the band being drawn and the one being written).
A frame whose smallest band does not fit the memory this machine has raises
``FrameTooLargeError`` with the figure it would need.
"""

from __future__ import annotations

import os

from ..errors import FrameTooLargeError
from ..frame import AOVS, resolved_dtype
from .tiling import FRAME_BUDGET_BYTES, MAX_TILE_SIDE, tile_side

_BYTES = {"f2": 2, "f4": 4}
GIB = 2.0**30


def pixel_bytes(aovs, half: bool) -> int:
    """Bytes per resolved pixel over the requested AOVs."""
    return sum(AOVS[a].channels * _BYTES[resolved_dtype(a, half)] for a in aovs)


def frame_streams(width: int, height: int, aovs, half: bool) -> bool:
    return width * height * pixel_bytes(aovs, half) > FRAME_BUDGET_BYTES


def max_target_side(ctx) -> int:
    """Largest render-target side the driver takes (texture, renderbuffer, viewport)."""
    info = ctx.info
    sides = [int(info.get("GL_MAX_TEXTURE_SIZE", 8192)),
             int(info.get("GL_MAX_RENDERBUFFER_SIZE", 8192))]
    dims = info.get("GL_MAX_VIEWPORT_DIMS")
    if dims:
        sides.append(int(min(dims)))
    return min(sides)


def tile_shape(width: int, height: int, samples: int, bytes_per_sample: int, aovs,
               half: bool, forced_side: int, target_side: int, banded: bool) -> tuple[int, int]:
    """(tile width, tile height) in image pixels. Square tiles within the target budget;
    a streamed frame's tile rows are also cut short enough that a band of the full width
    fits FRAME_BUDGET_BYTES / 2 (two bands live at once)."""
    side = forced_side if forced_side > 0 else tile_side(samples, bytes_per_sample, target_side)
    side = max(1, min(side, target_side // samples, MAX_TILE_SIDE))
    side_h = side
    if banded:
        row_bytes = width * pixel_bytes(aovs, half)
        side_h = max(1, min(side, FRAME_BUDGET_BYTES // 2 // max(row_bytes, 1)))
        check_fits(width, height, aovs, half, 2 * row_bytes * side_h +
                   side * side_h * samples * samples * bytes_per_sample)
    return side, side_h


def check_fits(width: int, height: int, aovs, half: bool, needed: int):
    available = available_bytes()
    if available is not None and needed > available:
        raise FrameTooLargeError(
            f"a {width}×{height} frame of {', '.join(aovs)} needs {needed / GIB:.1f} GiB "
            f"(two bands of its full width and one tile's targets), more than the "
            f"{available / GIB:.1f} GiB available")


def available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (Linux), else None (no check)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
