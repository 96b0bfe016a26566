"""The `tsm` glow gathered at the vertices of dense translucent meshes (setting
``tsmVertexGlow``; ``glsl/tsm_vertex_glow.comp``).

The glow of include/translucency_tsm.glsl varies over the diffusion length; on a mesh whose
edges are much shorter than that, gathering it once per vertex and interpolating it loses
nothing visible, and the walk (the ~19 ns per tap and sample that dominate a tsm frame on
llvmpipe) runs per vertex only when the capture or the mesh changed, never for a frame
whose light, prims and materials are static (the camera may move). The forward pass draws
these prims with a program variant that reads the interpolated values (TSM_VERTEX_GLOW)
instead of walking; everything per fragment stays per fragment (the glow's share at the
terminator and in shadow, the surface term, single scattering along the view ray).

Every capture slot (each distant light) is gathered, for the prims whose vertices carry
the glow (``translucency/vertex_rule.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from ..geometry.measure import vertex_areas
from ..gl.bindings import TSM_GLOW_GROUP, Ssbo, Unit
from ..gl.mips import BoxMips
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..lighting.kinds import soft
from ..lighting.layout import distant_clip
from ..prims.batches import BATCH_VERTICES
from ..shading.materials import material_uniforms, medium_uniforms
from ..snapshot import LightType
from ..translucency.slots import VERTEX_GLOW_SLOTS
from .tsm_glow_buffers import (
    GLOW_BYTES_PER_SLOT,
    IDENTITY,
    SUM_BYTES,
    GlowBatch,
    GlowEntry,
)

SHADER = "tsm_vertex_glow.comp"
GL_SHADER_STORAGE_BARRIER_BIT = 0x2000
GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT = 0x1
GL_BUFFER_UPDATE_BARRIER_BIT = 0x200       # before copying a buffer compute wrote


@dataclass(frozen=True)
class VertexGlow:
    """Prim path → its glow gathered at its vertices: (the buffers of the first
    ``read_slots`` capture slots, M each, and the summed pair: every slot's bounce, a
    dome's samples' glow)."""
    buffers: dict
    read_slots: int = 0

    def __contains__(self, prim_path) -> bool:
        return prim_path in self.buffers

    def get(self, prim_path: str, default=()):
        return self.buffers.get(prim_path, default)


class TsmVertexGlowPass:
    """Owns one glow buffer per qualifying prim (freed when the prim leaves, or by
    ``release``); the program belongs to the ProgramCache."""

    def __init__(self, param, rule):
        self.param = param
        self.rule = rule                            # translucency/vertex_rule.py (shared)
        self._entries: dict[str, GlowEntry] = {}
        self._batches: dict[tuple, GlowBatch] = {}  # (material, bounces) → its small prims
        # the glow capture, one target per capture slot: one target reused for a second
        # slot in the same frame kept the first slot's contents on llvmpipe (its clear and
        # points after the first slot's mips and gather were lost), so none is reused
        self._glow: list[RenderTarget] = []
        self._mips = BoxMips(param.ctx, param.programs)

    def run(self, prims, state, layout, shadows, material_versions,
            bouncing: set | None = None, rsm=None) -> VertexGlow:
        """``prims``: (GpuMesh, MaterialData) of the frame's vertex-tier prims; ``state``:
        the frame's TsmCapture of ``layout``'s lights; ``shadows``: their ShadowAtlas (a
        dome sample's share at the vertices reads it); ``bouncing``: the prims whose glow
        bounces (their plans'; None: all); ``rsm``: the lights' reflective shadow maps
        (their bounce off the opaque surfaces is gathered here too), or None."""
        st = self.param.settings
        if state is None or st.tsm_vertex_glow == "off":
            self._drop(set())
            self._drop_batches(set())
            return VertexGlow({})
        self._rsm = rsm
        drawn, fresh = [], []
        for g, material in prims:
            if not self.rule.qualifies(g, material):
                continue
            bounces = st.tsm_glow_bounce and (bouncing is None or g.prim_path in bouncing)
            key = (state.version, rsm.version if rsm is not None else 0,
                   g.geometry_version, g.transform_version,
                   material_versions.get(material.prim_path), bounces)
            entry = self._entry(g, state, key)
            drawn.append((g, material, entry))
            if entry.key != key:
                fresh.append((g, material, entry))
            entry.pending, entry.bounces = key, bounces
        read = min(state.stage_slots, VERTEX_GLOW_SLOTS)
        out = {g.prim_path: (tuple(e.buffers[:read]), e.combined) for g, _, e in drawn}
        self._drop(set(out))
        if fresh:
            group = [d for d in drawn if d[2].bounces]           # the prims that bounce
            bounce = bool(group) and not (len(group) == 1 and self.rule.convex(group[0][0]))
            # the bounce couples the prims: every one is gathered again with the fresh ones
            gathered = drawn if bounce else fresh
            singles, batches = self._batched(gathered)
            with self.param.timed_pass("tsm_vertex_glow"):
                for g, material, entry in singles:
                    for slot in range(len(state.clip_from_world)):
                        self._dispatch(*self._source(g), entry.buffers[slot], material,
                                       state, slot, {})
                for batch in batches:
                    for slot in range(len(state.clip_from_world)):
                        self._dispatch(*batch.source(), batch.glow[slot], batch.material,
                                       state, slot, {})
                self._barrier()
            if bounce:
                self._glow_bounce([d for d in singles if d[2].bounces],
                                  [b for b in batches if b.bounces], state)
            shadows.bind()
            with self.param.timed_pass("tsm_glow_sum"):
                for g, material, entry in singles:
                    self._combine(self._source(g), entry.buffers, entry.combined, material,
                                  state, layout)
                for batch in batches:
                    self._combine(batch.source(), batch.glow, batch.combined, batch.material,
                                  state, layout)
                self._barrier()
            for batch in batches:
                batch.scatter(self.param.ctx, len(state.clip_from_world))
            for _, _, entry in gathered:
                entry.key = entry.pending
        return VertexGlow(out, read)

    def _combine(self, source, buffers, combined, material, state, layout):
        """Every slot's bounce (× its light's diffuse weight) and a dome's samples' glow
        (× their share at each vertex) summed into ``combined``, one run per slot."""
        slot_light = {slot: i for i, slot in state.slots.items()}
        rsm = self._rsm
        for slot in range(len(state.clip_from_world)):
            i = slot_light[slot]
            light = layout.lights[i]
            rsm_slot = rsm.slots.get(i, -1) if rsm is not None else -1
            self._dispatch(*source, buffers[slot], material, state, slot, {
                **layout.uniforms(), **(rsm.uniforms() if rsm is not None else {}),
                "u_first": slot == 0, "u_weight": float(light.diffuse),
                "u_light": i, "u_dome": light.light_type == LightType.DOME_SAMPLE,
                "u_shadowed": layout.first_tile[i] >= 0, "u_soft": bool(soft(light)),
                "u_rsm_slot": rsm_slot},
                {"TSM_GLOW_COMBINE": 1, **({"RSM_ENABLED": 1} if rsm is not None else {})},
                combined=combined)

    def _entry(self, g, state, key) -> GlowEntry:
        size = len(g.data.points) * GLOW_BYTES_PER_SLOT
        slots = len(state.clip_from_world)
        entry = self._entries.get(g.prim_path)
        if entry is None or len(entry.buffers) != slots or entry.buffers[0].size != size:
            if entry is not None:
                entry.release()
            entry = self._entries[g.prim_path] = GlowEntry(
                None, [self.param.ctx.buffer(reserve=size) for _ in range(slots)], g,
                combined=self.param.ctx.buffer(reserve=len(g.data.points) * SUM_BYTES))
        return entry

    def _source(self, g):
        """(positions, normals, vertex count, world matrix, normal matrix) of one prim."""
        position, normals = g.vertex_buffers()
        world, normal = g.first_instance_matrices()
        return position, normals, len(g.data.points), world, normal

    def _batched(self, gathered):
        """Prims of one material with at most BATCH_VERTICES vertices each, two or more of
        them, are gathered as one batch (one dispatch per slot instead of one per prim:
        on llvmpipe each dispatch costs ~0.4 ms whatever its size); the rest one by one."""
        groups: dict[tuple, list] = {}
        singles = []
        for item in gathered:
            g, material, entry = item
            if len(g.data.points) <= BATCH_VERTICES:
                groups.setdefault((material.prim_path, entry.bounces), []).append(item)
            else:
                singles.append(item)
        batches = []
        for path, items in groups.items():
            if len(items) < 2:
                singles.extend(items)
                continue
            batch = self._batches.get(path)
            key = tuple((g.prim_path, g.geometry_version, g.transform_version)
                        for g, _, _ in items)
            slots = len(items[0][2].buffers)
            if batch is None or batch.key != key or len(batch.glow) != slots:
                if batch is not None:
                    batch.release()
                batch = self._batches[path] = GlowBatch.build(self.param.ctx, key, items, slots)
            batch.material, batch.bounces = items[0][1], path[1]
            batch.entries = [e for _, _, e in items]
            batches.append(batch)
        self._drop_batches(set(groups))
        return singles, batches

    def _drop_batches(self, keep: set):
        for path in [p for p in self._batches if p not in keep]:
            self._batches.pop(path).release()

    def _dispatch(self, position, normals, count: int, world, normal, out, material, state,
                  slot: int, extra: dict, defines=None, combined=None):
        """One run of tsm_vertex_glow.comp over ``count`` vertices (3 floats each in
        ``position`` and ``normals``, placed by ``world``/``normal``) for one capture slot,
        into ``out``."""
        prog = self.param.programs.compute(SHADER, {
            "TSM_SIZE": state.size, **(defines or {})})
        trans = material.translucent
        set_uniforms(prog, {**state.uniforms(), "u_world_from_object": world,
                            "u_normal_from_object": normal, "u_vertex_count": count,
                            "u_slot": slot, **medium_uniforms(trans), **extra})
        position.bind_to_storage_buffer(Ssbo.GLOW_POSITIONS)
        normals.bind_to_storage_buffer(Ssbo.GLOW_NORMALS)
        out.bind_to_storage_buffer(Ssbo.GLOW_OUT)
        if combined is not None:
            combined.bind_to_storage_buffer(Ssbo.GLOW_COMBINED)
        prog.run((count + TSM_GLOW_GROUP - 1) // TSM_GLOW_GROUP, 1, 1)

    def _barrier(self):
        """After a batch of dispatches (each writes only its own prim's buffer), before
        anything reads them as storage or vertex attributes."""
        self.param.ctx.memory_barrier(GL_SHADER_STORAGE_BARRIER_BIT
                                      | GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT
                                      | GL_BUFFER_UPDATE_BARRIER_BIT)

    def _glow_bounce(self, drawn, batches, state):
        """Per capture slot: the glow capture from that light's far side (every vertex
        facing away from it splatted with the power it sends out, tsm_glow_splat.vert),
        then its bounce added at every qualifying prim's vertices (translucency_tsm.glsl
        tsm_glow_bounce). ``batches`` splat and gather as one draw and one dispatch each."""
        ctx, size = self.param.ctx, state.size
        prog = self.param.programs.program("tsm_glow_splat.vert", "tsm_glow_splat.frag")
        units = (Unit.GLOW_POSITION, Unit.GLOW_POWER, Unit.GLOW_NORMAL)
        with self.param.timed_pass("tsm_glow_bounce"):
            for slot in range(len(state.clip_from_world)):
                to_light = np.asarray(state.to_light[slot], float)
                clip = distant_clip(-to_light, state.centre, state.radius)
                while len(self._glow) <= slot:
                    self._glow.append(RenderTarget(ctx, (4, 4, 4)))
                target = self._glow[slot].ensure(size, size)
                self._mips.prepare(target.textures)
                target.begin((0.0, 0.0, 0.0, 0.0), 1.0)
                ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                ctx.enable(moderngl.BLEND)
                ctx.blend_func = moderngl.ONE, moderngl.ONE
                set_uniforms(prog, {"u_clip_from_world": mat4_bytes(clip),
                                    "u_to_light": tuple(float(x) for x in to_light)})
                for g, material, entry in drawn:
                    world, normal = g.first_instance_matrices()
                    set_uniforms(prog, {"u_albedo": material_uniforms(material)["u_diffuse"],
                                        "u_world_from_object": world,
                                        "u_normal_from_object": normal})
                    self._splat_vao(g, entry, prog, slot).render(moderngl.POINTS)
                for batch in batches:
                    set_uniforms(prog, {"u_albedo": material_uniforms(batch.material)["u_diffuse"],
                                        "u_world_from_object": IDENTITY,
                                        "u_normal_from_object": IDENTITY})
                    batch.splat_vao(ctx, prog, slot).render(moderngl.POINTS)
                ctx.disable(moderngl.BLEND)
                self._mips.build(target.textures)
                for tex, unit in zip(target.textures, units):
                    tex.filter = (moderngl.NEAREST_MIPMAP_NEAREST, moderngl.NEAREST)
                    tex.use(unit)
                extra = {"u_tsm_glow_position": units[0], "u_tsm_glow_power": units[1],
                         "u_tsm_glow_normal": units[2],
                         "u_tsm_glow_clip_from_world": mat4_bytes(clip),
                         "u_tsm_glow_texel": float(state.texel)}
                for g, material, entry in drawn:
                    self._dispatch(*self._source(g), entry.buffers[slot], material, state,
                                   slot, extra, {"TSM_GLOW_BOUNCE": 1})
                for batch in batches:
                    self._dispatch(*batch.source(), batch.glow[slot], batch.material, state,
                                   slot, extra, {"TSM_GLOW_BOUNCE": 1})
                self._barrier()

    def _splat_vao(self, g, entry, prog, slot: int):
        """The splat's vertex array reading one slot's glow buffer (areas rebuilt when the
        geometry or placement changed)."""
        versions = (g.geometry_version, g.transform_version)
        if entry.areas_key != versions:
            for vao in (entry.splat or {}).values():
                vao.release()
            if entry.areas is not None:
                entry.areas.release()
            areas = vertex_areas(g.data.points, g.data.indices, g.first_instance_world())
            entry.areas = self.param.ctx.buffer(areas.astype(np.float32).tobytes())
            entry.splat, entry.areas_key = {}, versions
        if slot not in entry.splat:
            position, normals = g.vertex_buffers()
            entry.splat[slot] = self.param.ctx.vertex_array(prog, [
                (position, "3f", "in_position"), (normals, "3f", "in_normal"),
                (entry.buffers[slot], "4f 4f", "in_tsm_glow", "in_tsm_bounce"),
                (entry.areas, "f", "in_area")])
        return entry.splat[slot]

    def read(self, prim_path: str, slot: int = 0):
        """(M, bounce) per vertex (V, 3) each of a prim gathered this frame for a capture
        slot, or None."""
        entry = self._entries.get(prim_path)
        if entry is None:
            return None
        glow = np.frombuffer(entry.buffers[slot].read(), np.float32).reshape(-1, 2, 4)
        return glow[:, 0, :3], glow[:, 1, :3]

    def _drop(self, keep: set):
        for path in [p for p in self._entries if p not in keep]:
            self._entries.pop(path).release()

    def release(self):
        self._drop(set())
        self._drop_batches(set())
        self._mips.release()
        for target in self._glow:
            target.release()
        self._glow = []
