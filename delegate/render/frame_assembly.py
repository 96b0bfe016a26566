"""Frames assembled from tile readbacks: a ``PendingFrame`` whose last readback is still
in flight (the caller queues the next frame before fetching it), and the band iterator of
frames too big to hold whole.

Tiles are fetched one behind the one being drawn, so the copy of tile k overlaps the
drawing of tile k+1; a frame's arrays are allocated once (float16 for the colour-like
AOVs of a half output, float32 otherwise) and each tile is copied into its rectangle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..frame import AOVS, Frame, resolved_dtype
from .tiling import Tile

_NUMPY = {"f2": np.float16, "f4": np.float32}


def frame_arrays(width: int, height: int, aovs, half: bool) -> dict[str, np.ndarray]:
    return {a: np.empty((height, width, AOVS[a].channels), _NUMPY[resolved_dtype(a, half)])
            for a in aovs}


def store_tile(ticket, arrays: dict[str, np.ndarray], origin: tuple[int, int] = (0, 0)):
    """Fetch a tile's readback into its rectangle of ``arrays`` (whose top-left pixel is
    image pixel ``origin``). A tile that is the whole array is read in place."""
    tile: Tile = ticket.tag
    x0, y0 = tile.x0 - origin[0], tile.y0 - origin[1]
    first = next(iter(arrays.values()))
    if (x0, y0) == (0, 0) and first.shape[:2] == (tile.height, tile.width):
        ticket.fetch(into=arrays)
        return
    for name, arr in ticket.fetch().items():
        arrays[name][y0:y0 + tile.height, x0:x0 + tile.width] = arr


@dataclass
class FrameJob:
    """What one submitted frame carries until it is fetched (filled by the Renderer)."""
    width: int
    height: int
    aovs: tuple[str, ...]
    half: bool
    metadata: dict
    stats: object                 # the frame's FrameStats (the Renderer starts a new one)
    time_code: float
    started: float
    tiles: int = 1
    submit_ms: float = 0.0
    arrays: dict = field(default_factory=dict)


class PendingFrame:
    """A submitted frame; ``result()`` fetches what is still in flight and returns the
    Frame. Fetch it before the Renderer is closed."""

    def __init__(self, job: FrameJob, last_ticket):
        self.job = job
        self._ticket = last_ticket
        self._frame: Frame | None = None

    def result(self) -> Frame:
        if self._frame is None:
            t0 = time.perf_counter()
            job = self.job
            if self._ticket is not None:
                store_tile(self._ticket, job.arrays)
                self._ticket = None
            fetch_ms = (time.perf_counter() - t0) * 1e3
            self._frame = build_frame(job, job.arrays, fetch_ms)
        return self._frame


def build_frame(job: FrameJob, arrays: dict, fetch_ms: float) -> Frame:
    wall_ms = job.submit_ms + fetch_ms
    metadata = dict(job.metadata, **{"hdjade:renderTimeMs": round(wall_ms, 3)})
    stats = {"time": job.time_code, "wall_ms": round(wall_ms, 3), **job.stats.as_dict(),
             "tiles": job.tiles, "readback_ms": round(fetch_ms, 3)}
    return Frame(job.width, job.height, arrays, metadata, stats)


@dataclass
class Band:
    """Rows ``y0 … y1`` (from the top) of a frame streamed band by band."""
    y0: int
    y1: int
    aovs: dict[str, np.ndarray]


class BandedFrame:
    """A frame rendered one band (tile row) at a time: ``width``, ``height``, ``metadata``
    up front; iterate for the bands, top first; ``stats`` is complete after the last."""

    def __init__(self, job: FrameJob, bands_iter):
        self.job = job
        self.width, self.height = job.width, job.height
        self.metadata = dict(job.metadata, **{"hdjade:renderTimeMs": round(job.submit_ms, 3)})
        self._bands = bands_iter
        self.stats: dict = {}

    def __iter__(self):
        t0 = time.perf_counter()
        yield from self._bands
        self.stats = build_frame(self.job, {}, (time.perf_counter() - t0) * 1e3).stats
