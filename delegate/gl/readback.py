"""Asynchronous readback through pixel-buffer objects.

``issue`` queues ``glReadPixels`` of some framebuffer attachments into a pixel-pack
buffer and returns at once; ``Ticket.fetch`` copies the buffer into numpy arrays later,
by which time the driver has usually finished the copy, so the caller can queue more
rendering in between (frame N's fetch and EXR write overlap frame N+1's rendering). A
free buffer is taken from a small pool and given back on fetch: two frames in flight use
two (double buffering), a tiled frame one more.

Owned by a pass; ``release()`` frees the buffers (tickets not fetched by then are void).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from .targets import DTYPE_BYTES

_NUMPY = {"f1": np.uint8, "f2": np.float16, "f4": np.float32}


@dataclass(frozen=True)
class Plane:
    """One attachment to read: ``components`` channels of attachment ``index`` as ``dtype``."""
    name: str
    index: int
    components: int
    dtype: str

    def nbytes(self, width: int, height: int) -> int:
        return width * height * self.components * DTYPE_BYTES[self.dtype]


@dataclass
class Ticket:
    readback: Readback
    buffer: moderngl.Buffer
    planes: tuple[Plane, ...]
    size: tuple[int, int]
    offsets: tuple[int, ...]
    tag: object = None                 # the caller's (e.g. the tile)
    done: bool = field(default=False)

    def fetch(self, into: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Arrays (height, width, components) in the framebuffer's row order; with
        ``into``, planes are read straight into those C-contiguous arrays."""
        if self.done:
            raise RuntimeError("readback ticket fetched twice")
        w, h = self.size
        out = {}
        for plane, offset in zip(self.planes, self.offsets):
            arr = (into or {}).get(plane.name)
            if arr is None:
                arr = np.empty((h, w, plane.components), _NUMPY[plane.dtype])
            self.buffer.read_into(arr, size=plane.nbytes(w, h), offset=offset)
            out[plane.name] = arr
        self.done = True
        self.readback._free.append(self.buffer)
        return out


class Readback:
    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._free: list[moderngl.Buffer] = []
        self._all: list[moderngl.Buffer] = []

    def issue(self, fbo: moderngl.Framebuffer, planes, size: tuple[int, int],
              tag=None) -> Ticket:
        w, h = size
        offsets, total = [], 0
        for p in planes:
            offsets.append(total)
            total += -(-p.nbytes(w, h) // 16) * 16
        buf = self._take(total)
        for p, offset in zip(planes, offsets):
            fbo.read_into(buf, viewport=(0, 0, w, h), components=p.components,
                          attachment=p.index, alignment=1, dtype=p.dtype, write_offset=offset)
        return Ticket(self, buf, tuple(planes), (w, h), tuple(offsets), tag)

    def _take(self, nbytes: int) -> moderngl.Buffer:
        for i, b in enumerate(self._free):
            if b.size >= nbytes:
                return self._free.pop(i)
        if self._free:                      # too small: grow the smallest free one
            b = self._free.pop(0)
            self._all.remove(b)
            b.release()
        b = self.ctx.buffer(reserve=max(nbytes, 16))
        self._all.append(b)
        return b

    def release(self):
        for b in self._all:
            b.release()
        self._all.clear()
        self._free.clear()
