"""The per-vertex glow buffers of passes/tsm_vertex_glow.py: one prim's (GlowEntry: one
buffer per capture slot, read by the forward pass as vertex attributes) and a batch of
small prims of one material gathered as one (GlowBatch: world positions, normals and
vertex areas back to back, its glow scattered into each prim's own buffers). Owned by
TsmVertexGlowPass, which releases them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.measure import vertex_areas
from ..prims.batches import merged_data

GLOW_BYTES_PER_SLOT = 32      # per vertex and slot, two vec4: M, bounce
SUM_BYTES = 48                # per vertex, three vec4: every slot's bounce, a dome's glow, the
                              # lights' bounce off the opaque surfaces
IDENTITY = np.eye(4, dtype="f4").tobytes()


@dataclass
class GlowEntry:
    key: tuple
    buffers: list                # per capture slot: the per-vertex glow (two vec4 each)
    mesh: object = None          # its GpuMesh: VAOs naming the buffers are dropped with it
    areas: object = None         # per-vertex world area (the glow splat's), and its versions
    areas_key: tuple = None
    splat: dict = None           # slot → the splat program's vertex array
    pending: tuple = None        # the key it is being gathered for this frame
    bounces: bool = False        # its glow bounces this frame (its plan's)
    combined: object = None      # per vertex (SUM_BYTES): the slots' bounce, a dome's glow, the
                                 # opaque surfaces' bounce

    def release(self):
        self.mesh.drop_vaos()
        for obj in (*(self.splat or {}).values(), self.areas, *self.buffers, self.combined):
            if obj is not None:
                obj.release()


@dataclass
class GlowBatch:
    """Small prims of one material gathered as one: their world positions, normals and
    vertex areas back to back, one glow buffer per slot, copied into each prim's own
    buffers (which the forward pass reads) after the gather and bounce."""
    key: tuple
    positions: object
    normals: object
    areas: object
    glow: list
    ranges: list                 # per prim (first vertex, count), in key order
    count: int
    material: object = None
    entries: list = None
    splat: dict = None
    bounces: bool = True
    combined: object = None

    @classmethod
    def build(cls, ctx, key, items, slots: int) -> GlowBatch:
        merged = merged_data("<glow batch>", [g.data for g, _, _ in items])   # world space
        counts = [len(g.data.points) for g, _, _ in items]
        firsts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)

        def buf(a):
            return ctx.buffer(np.ascontiguousarray(a, np.float32).tobytes())

        count = len(merged.points)
        return cls(key, buf(merged.points), buf(merged.normals),
                   buf(vertex_areas(merged.points, merged.indices)),
                   [ctx.buffer(reserve=count * GLOW_BYTES_PER_SLOT) for _ in range(slots)],
                   list(zip(firsts.tolist(), counts)), count, splat={},
                   combined=ctx.buffer(reserve=count * SUM_BYTES))

    def source(self):
        return self.positions, self.normals, self.count, IDENTITY, IDENTITY

    def splat_vao(self, ctx, prog, slot: int):
        if slot not in self.splat:
            self.splat[slot] = ctx.vertex_array(prog, [
                (self.positions, "3f", "in_position"), (self.normals, "3f", "in_normal"),
                (self.glow[slot], "4f 4f", "in_tsm_glow", "in_tsm_bounce"),
                (self.areas, "f", "in_area")])
        return self.splat[slot]

    def scatter(self, ctx, slots: int):
        """Each prim's range of the batch's glow into its own buffers."""
        for entry, (first, count) in zip(self.entries, self.ranges):
            for slot in range(slots):
                ctx.copy_buffer(entry.buffers[slot], self.glow[slot],
                                count * GLOW_BYTES_PER_SLOT, first * GLOW_BYTES_PER_SLOT, 0)
            ctx.copy_buffer(entry.combined, self.combined, count * SUM_BYTES, first * SUM_BYTES, 0)

    def release(self):
        for obj in (*(self.splat or {}).values(), self.positions, self.normals, self.areas,
                    *self.glow, self.combined):
            obj.release()
