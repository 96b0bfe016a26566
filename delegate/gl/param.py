"""Shared render state handed to every GPU prim and pass (never a module global)."""

from __future__ import annotations

import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field

import moderngl

from ..gl.shaders import ProgramCache
from ..settings import RenderSettings


@dataclass
class FrameStats:
    """Per-frame counters reported by ``--stats``."""

    passes: Counter = field(default_factory=Counter)
    gpu_ms: dict = field(default_factory=dict)
    synced_prims: int = 0
    uploads: int = 0
    uploaded_bytes: int = 0
    shadow_proxy_tiles: int = 0     # shadow tiles a caster drew as its decimated proxy
    plans: dict = field(default_factory=dict)   # prim → its translucency PrimPlan
    approximations: list = field(default_factory=list)   # (prim or light, what and why)

    def as_dict(self) -> dict:
        return {"passes": dict(self.passes), "gpu_ms": {k: round(v, 3) for k, v in self.gpu_ms.items()},
                "synced_prims": self.synced_prims, "uploads": self.uploads,
                "uploaded_bytes": self.uploaded_bytes, "shadow_proxy_tiles": self.shadow_proxy_tiles,
                "plans": {path: plan.as_dict() for path, plan in sorted(self.plans.items())},
                "approximations": [{"subject": s, "what": w} for s, w in self.approximations]}


class RenderParam:
    """The GL context, the program cache, the settings and this frame's stats.

    Owned by the Renderer, which releases the programs in ``release()``."""

    def __init__(self, ctx: moderngl.Context, settings: RenderSettings, profile: bool = False):
        self.ctx = ctx
        self.profile = profile
        self.settings = settings
        self.programs = ProgramCache(ctx)
        self.stats = FrameStats()
        renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
        # software rasterizers answer timer queries with submit-side times; a pass's
        # synchronised wall time is its real cost there
        self.gpu_timer_trusted = not any(s in renderer for s in ("llvmpipe", "softpipe", "swrast"))
        self._queries: dict[str, moderngl.Query] = {}

    def new_frame(self):
        self.stats = FrameStats()

    def upload(self, buffer_or_texture, data: bytes):
        buffer_or_texture.write(data)
        self.stats.uploads += 1
        self.stats.uploaded_bytes += len(data)

    def buffer(self, data: bytes) -> moderngl.Buffer:
        self.stats.uploads += 1
        self.stats.uploaded_bytes += len(data)
        return self.ctx.buffer(data)

    @contextmanager
    def timed_pass(self, name: str):
        """Counts the pass; with ``profile`` on, also measures its GPU time (ms).

        Profiling synchronises after every pass (``finish``), which serialises CPU and
        GPU: it is for ``--stats`` and benchmark breakdowns, never for production frames."""
        if not self.profile:
            yield
            self.stats.passes[name] += 1
            return
        query = self._queries.get(name)
        if query is None:
            query = self._queries[name] = self.ctx.query(time=True)
        start = time.perf_counter()
        with query:
            yield
        self.ctx.finish()
        wall_ms = (time.perf_counter() - start) * 1e3
        self.stats.passes[name] += 1
        gpu_ms = query.elapsed / 1e6
        # a timer query may also answer garbage (2^32 ns seen on llvmpipe)
        trusted = self.gpu_timer_trusted and 0.0 < gpu_ms <= wall_ms * 1.5 + 0.5
        elapsed = gpu_ms if trusted else wall_ms
        self.stats.gpu_ms[name] = self.stats.gpu_ms.get(name, 0.0) + elapsed

    def release(self):
        self.programs.release()
