"""Tiles for big frames (GL-free): an image whose supersampled targets would not fit one
render target is drawn tile by tile, each through a camera sub-frustum.

A tile is a rectangle of image pixels (``y`` from the top). Its clip matrix is the full
view's clip matrix followed by the NDC → tile-NDC affine map, so every sample keeps the
position it has in the full frame: tiles meet at pixel boundaries (no sample is drawn
twice or missed) and give the full frame's pixels up to float rounding of the vertex
positions. Depth (clip z and w) is untouched.

Memory: the supersampled targets of one tile stay within ``TARGET_BUDGET_BYTES``; the
resolved frame is held in memory up to ``FRAME_BUDGET_BYTES`` and streamed to the output
in bands of one tile row above it (``Renderer.render_bands``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Bytes of supersampled attachments (colour + AOVs + depth) one tile may allocate.
TARGET_BUDGET_BYTES = 256 * 2**20
# Largest resolved frame kept whole in memory; bigger frames stream band by band.
FRAME_BUDGET_BYTES = 256 * 2**20
# Largest tile side in image pixels (keeps a tile row's band small for huge frames).
MAX_TILE_SIDE = 4096


@dataclass(frozen=True)
class Tile:
    x0: int
    y0: int   # top row, counted from the top of the image
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0


def tile_side(samples: int, bytes_per_sample: int, max_target_side: int,
              budget_bytes: int = TARGET_BUDGET_BYTES) -> int:
    """Largest tile side (image pixels) whose S×S-supersampled targets fit the budget and
    the driver's largest render target."""
    by_budget = math.isqrt(max(budget_bytes // max(bytes_per_sample, 1), 1))
    return max(1, min(by_budget, max_target_side) // max(samples, 1))


def plan_tiles(width: int, height: int, side: int, side_h: int | None = None) -> list[Tile]:
    """Row-major tiles (top row first) of nearly equal size, at most ``side`` wide and
    ``side_h`` (default ``side``) tall."""
    side = max(1, min(side, MAX_TILE_SIDE))
    side_h = max(1, min(side_h or side, MAX_TILE_SIDE))
    cols, rows = -(-width // side), -(-height // side_h)
    xs = [width * i // cols for i in range(cols + 1)]
    ys = [height * j // rows for j in range(rows + 1)]
    return [Tile(xs[i], ys[j], xs[i + 1], ys[j + 1]) for j in range(rows) for i in range(cols)]


def tile_rows(tiles: list[Tile]) -> list[list[Tile]]:
    """Tiles grouped by row (a band of the image), top band first."""
    rows: dict[int, list[Tile]] = {}
    for t in tiles:
        rows.setdefault(t.y0, []).append(t)
    return [rows[y] for y in sorted(rows)]


def tile_from_frame_ndc(width: int, height: int, tile: Tile) -> np.ndarray:
    """4×4 matrix taking full-frame clip coordinates to the tile's clip coordinates."""
    tw, th = tile.width, tile.height
    m = np.eye(4)
    m[0, 0], m[0, 3] = width / tw, (width - 2.0 * tile.x0 - tw) / tw
    m[1, 1], m[1, 3] = height / th, (2.0 * tile.y0 + th - height) / th
    return m
