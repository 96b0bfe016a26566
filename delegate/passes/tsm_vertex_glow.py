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

Every capture slot (each distant light) is gathered; a prim qualifies when it has one
instance, it is closed (not double-sided), has no normal map, and its mean edge is at most
VERTEX_EDGE_FRACTION of the shortest glow length, 1/σ_tr of its clearest channel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import moderngl

from ..gl.mips import BoxMips
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..render.light_layout import distant_clip

SHADER = "tsm_vertex_glow.comp"
GROUP = 64                    # = TSM_GLOW_GROUP
GLOW_BYTES_PER_SLOT = 32      # per vertex and slot, two vec4: M, bounce
VERTEX_EDGE_FRACTION = 0.5    # mean edge ≤ this × 1/σ_tr,min (world units)
GLOW_POSITION_UNIT, GLOW_POWER_UNIT, GLOW_NORMAL_UNIT = 14, 15, 16   # after the capture's
GL_SHADER_STORAGE_BARRIER_BIT = 0x2000
GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT = 0x1


@dataclass
class _Entry:
    key: tuple
    buffers: list                # per capture slot: the per-vertex glow (two vec4 each)
    mesh: object = None          # its GpuMesh: VAOs naming the buffers are dropped with it
    areas: object = None         # per-vertex world area (the glow splat's), and its key
    areas_key: tuple = None
    splat: dict = None           # slot → the splat program's vertex array

    def release(self):
        self.mesh.drop_vaos()
        for obj in (*(self.splat or {}).values(), self.areas, *self.buffers):
            if obj is not None:
                obj.release()


def mean_edge(points: np.ndarray, indices: np.ndarray, world_from_object: np.ndarray) -> float:
    """Mean triangle edge length in world units."""
    p = np.asarray(points, np.float64) @ np.asarray(world_from_object)[:3, :3].T
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return np.inf
    e = [np.linalg.norm(p[tri[:, a]] - p[tri[:, b]], axis=1) for a, b in ((0, 1), (1, 2), (2, 0))]
    return float(np.mean(e))


def vertex_areas(points, indices, world_from_object) -> np.ndarray:
    """Each vertex's share of the surface (a third of its triangles' areas), world units²."""
    m = np.asarray(world_from_object, np.float64)
    p = np.asarray(points, np.float64) @ m[:3, :3].T
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    a = 0.5 * np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]),
                             axis=1)
    out = np.zeros(len(p))
    for k in range(3):
        np.add.at(out, tri[:, k], a / 3.0)
    return out


CONVEX_SAMPLES = 64           # vertices tested against every face plane
CONVEX_TOLERANCE = 1e-4       # × the mesh's extent: in front of a plane by more is concave
CONVEX_CHUNK = 8192           # faces per numpy block (memory)


def is_convex(points, indices) -> bool:
    """No sampled vertex lies in front of any face's plane (CONVEX_SAMPLES vertices spread
    over the index range, against every face). A dent no sampled vertex sits in can be
    missed: its bounce is as small as it is."""
    p = np.asarray(points, np.float64)
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    if len(tri) < 4:
        return True
    extent = float(np.max(np.ptp(p, axis=0))) or 1.0
    sample = p[np.linspace(0, len(p) - 1, min(CONVEX_SAMPLES, len(p))).astype(int)]
    for lo in range(0, len(tri), CONVEX_CHUNK):
        t = tri[lo:lo + CONVEX_CHUNK]
        a = p[t[:, 0]]
        n = np.cross(p[t[:, 1]] - a, p[t[:, 2]] - a)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        ahead = sample @ n.T - np.einsum("ij,ij->i", a, n)[None, :]
        if ahead.max() > CONVEX_TOLERANCE * extent:
            return False
    return True


def dense_enough(edge: float, sigma_s, sigma_a) -> bool:
    """Whether a mesh of mean edge ``edge`` resolves the glow of this medium (σ per world
    unit): edge ≤ VERTEX_EDGE_FRACTION / σ_tr of the clearest channel."""
    s, a = np.asarray(sigma_s, float), np.asarray(sigma_a, float)
    tr = np.sqrt(3.0 * a * (s + a))
    tr_min = float(np.min(tr))
    return tr_min <= 0.0 or edge * tr_min <= VERTEX_EDGE_FRACTION


class TsmVertexGlowPass:
    """Owns one glow buffer per qualifying prim (freed when the prim leaves, or by
    ``release``); the program belongs to the ProgramCache."""

    def __init__(self, param):
        self.param = param
        self._entries: dict[str, _Entry] = {}
        self._edges: dict[str, tuple] = {}      # prim → (geometry, transform versions, edge)
        self._convexity: dict[str, tuple] = {}  # prim → (versions, convex)
        # the glow capture, one target per capture slot: one target reused for a second
        # slot in the same frame kept the first slot's contents on llvmpipe (its clear and
        # points after the first slot's mips and gather were lost), so none is reused
        self._glow: list[RenderTarget] = []
        self._mips = BoxMips(param.ctx, param.programs)

    def run(self, prims, state, capture_version: int, material_versions) -> dict:
        """``prims``: (GpuMesh, MaterialData) of the frame's translucent prims in view;
        ``state``: the capture's TsmState. Returns prim path → glow buffer."""
        st = self.param.settings
        if state is None or st.tsm_vertex_glow == "off":
            self._drop(set())
            return {}
        out, drawn, fresh = {}, [], False
        for g, material in prims:
            if not self._qualifies(g, material):
                continue
            key = (capture_version, g.geometry_version, g.transform_version,
                   material_versions.get(material.prim_path), st.tsm_glow_bounce)
            entry = self._entries.get(g.prim_path)
            if entry is None or entry.key != key:
                entry = self._gather(g, material, state, key, entry)
                self._entries[g.prim_path] = entry
                fresh = True
            out[g.prim_path] = tuple(entry.buffers)
            drawn.append((g, material, entry))
        self._drop(set(out))
        if fresh and drawn and st.tsm_glow_bounce and not (
                len(drawn) == 1 and self._convex(drawn[0][0])):
            self._glow_bounce(drawn, state)
        return out

    def _qualifies(self, g, material) -> bool:
        d, trans, surf = g.data, material.translucent, material.surface
        if trans is None or d.instance_count != 1 or d.double_sided:
            return False
        if surf is not None and surf.texture("normal") is not None:
            return False
        versions = (g.geometry_version, g.transform_version)
        cached = self._edges.get(g.prim_path)
        if cached is None or cached[0] != versions:
            cached = self._edges[g.prim_path] = (versions, mean_edge(
                d.points, d.indices, d.world_from_object if d.instance_transforms is None
                else d.world_from_object @ d.instance_transforms[0]))
        return dense_enough(cached[1], trans.sigma_s_scene, trans.sigma_a_scene)

    def _convex(self, g) -> bool:
        """Whether the prim is convex (cached per geometry and placement): then no part of
        it faces another and, alone, its glow has nothing to bounce to."""
        versions = (g.geometry_version, g.transform_version)
        cached = self._convexity.get(g.prim_path)
        if cached is None or cached[0] != versions:
            d = g.data
            cached = self._convexity[g.prim_path] = (versions, is_convex(d.points, d.indices))
        return cached[1]

    def _gather(self, g, material, state, key, entry) -> _Entry:
        size = len(g.data.points) * GLOW_BYTES_PER_SLOT
        slots = len(state.clip_from_world)
        if entry is None or len(entry.buffers) != slots or entry.buffers[0].size != size:
            if entry is not None:
                entry.release()
            entry = _Entry(key, [self.param.ctx.buffer(reserve=size) for _ in range(slots)], g)
        with self.param.timed_pass("tsm_vertex_glow"):
            for slot in range(len(state.clip_from_world)):
                self._dispatch(g, material, state, entry, slot, {})
        entry.key = key
        return entry

    def _dispatch(self, g, material, state, entry, slot: int, extra: dict, defines=None):
        """One run of tsm_vertex_glow.comp over the mesh's vertices for one capture slot."""
        count = len(g.data.points)
        prog = self.param.programs.compute(SHADER, {
            "TSM_SIZE": state.size, "MAX_TSM_LIGHTS": len(state.uniforms()["u_tsm_texel"]),
            **(defines or {})})
        trans = material.translucent
        world, normal = g.first_instance_matrices()
        set_uniforms(prog, {**state.uniforms(), "u_world_from_object": world,
                            "u_normal_from_object": normal, "u_vertex_count": count,
                            "u_slot": slot, "u_to_light": tuple(float(x) for x in state.to_light[slot]),
                            "u_sigma_s": tuple(float(x) for x in trans.sigma_s_scene),
                            "u_sigma_a": tuple(float(x) for x in trans.sigma_a_scene), **extra})
        position, normals = g.vertex_buffers()
        position.bind_to_storage_buffer(0)
        normals.bind_to_storage_buffer(1)
        entry.buffers[slot].bind_to_storage_buffer(2)
        prog.run((count + GROUP - 1) // GROUP, 1, 1)
        self.param.ctx.memory_barrier(GL_SHADER_STORAGE_BARRIER_BIT
                                      | GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT)

    def _glow_bounce(self, drawn, state):
        """Per capture slot: the glow capture from that light's far side (every vertex
        facing away from it splatted with the power it sends out, tsm_glow_splat.vert),
        then its bounce added at every qualifying prim's vertices (translucency_tsm.glsl
        tsm_glow_bounce)."""
        ctx, size = self.param.ctx, state.size
        prog = self.param.programs.program("tsm_glow_splat.vert", "tsm_glow_splat.frag")
        units = (GLOW_POSITION_UNIT, GLOW_POWER_UNIT, GLOW_NORMAL_UNIT)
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
                    set_uniforms(prog, {"u_albedo": tuple(float(x) for x in
                                                          material.translucent.surface_albedo),
                                        "u_world_from_object": world,
                                        "u_normal_from_object": normal})
                    self._splat_vao(g, entry, prog, slot).render(moderngl.POINTS)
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
                    self._dispatch(g, material, state, entry, slot, extra,
                                   {"TSM_GLOW_BOUNCE": 1})

    def _splat_vao(self, g, entry, prog, slot: int):
        """The splat's vertex array reading one slot's glow buffer (areas rebuilt when the
        geometry or placement changed)."""
        key = (g.geometry_version, g.transform_version)
        if entry.areas_key != key:
            d = g.data
            world = d.world_from_object if d.instance_transforms is None else \
                d.world_from_object @ d.instance_transforms[0]
            for vao in (entry.splat or {}).values():
                vao.release()
            if entry.areas is not None:
                entry.areas.release()
            entry.areas = self.param.ctx.buffer(
                vertex_areas(d.points, d.indices, world).astype(np.float32).tobytes())
            entry.splat, entry.areas_key = {}, key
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
        self._edges.clear()
        self._convexity.clear()
        self._mips.release()
        for target in self._glow:
            target.release()
        self._glow = []
