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

A prim qualifies when the frame has one capture slot (one distant key light), it has one
instance, it is closed (not double-sided), has no normal map, and its mean edge is at most
VERTEX_EDGE_FRACTION of the shortest glow length, 1/σ_tr of its clearest channel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gl.uniforms import mat4_bytes, set_uniforms

SHADER = "tsm_vertex_glow.comp"
GROUP = 64                    # = TSM_GLOW_GROUP
GLOW_BYTES_PER_VERTEX = 32    # two vec4: M, bounce
VERTEX_EDGE_FRACTION = 0.5    # mean edge ≤ this × 1/σ_tr,min (world units)
GL_SHADER_STORAGE_BARRIER_BIT = 0x2000
GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT = 0x1


@dataclass
class _Entry:
    key: tuple
    buffer: object
    mesh: object = None          # its GpuMesh: VAOs naming the buffer are dropped with it


def mean_edge(points: np.ndarray, indices: np.ndarray, world_from_object: np.ndarray) -> float:
    """Mean triangle edge length in world units."""
    p = np.asarray(points, np.float64) @ np.asarray(world_from_object)[:3, :3].T
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return np.inf
    e = [np.linalg.norm(p[tri[:, a]] - p[tri[:, b]], axis=1) for a, b in ((0, 1), (1, 2), (2, 0))]
    return float(np.mean(e))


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

    def run(self, prims, state, capture_version: int, material_versions) -> dict:
        """``prims``: (GpuMesh, MaterialData) of the frame's translucent prims in view;
        ``state``: the capture's TsmState. Returns prim path → glow buffer."""
        st = self.param.settings
        if state is None or len(state.clip_from_world) != 1 or st.tsm_vertex_glow == "off":
            self._drop(set())
            return {}
        out = {}
        for g, material in prims:
            if not self._qualifies(g, material):
                continue
            key = (capture_version, g.geometry_version, g.transform_version,
                   material_versions.get(material.prim_path))
            entry = self._entries.get(g.prim_path)
            if entry is None or entry.key != key:
                entry = self._gather(g, material, state, key, entry)
                self._entries[g.prim_path] = entry
            out[g.prim_path] = entry.buffer
        self._drop(set(out))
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

    def _gather(self, g, material, state, key, entry) -> _Entry:
        ctx = self.param.ctx
        count = len(g.data.points)
        size = count * GLOW_BYTES_PER_VERTEX
        if entry is None or entry.buffer.size != size:
            if entry is not None:
                entry.mesh.drop_vaos()
                entry.buffer.release()
            entry = _Entry(key, ctx.buffer(reserve=size), g)
        prog = self.param.programs.compute(SHADER, {
            "TSM_SIZE": state.size, "MAX_TSM_LIGHTS": len(state.uniforms()["u_tsm_texel"])})
        trans = material.translucent
        world, normal = g.first_instance_matrices()
        set_uniforms(prog, {**state.uniforms(), "u_world_from_object": world,
                            "u_normal_from_object": normal, "u_vertex_count": count,
                            "u_slot": 0, "u_to_light": tuple(float(x) for x in state.to_light[0]),
                            "u_sigma_s": tuple(float(x) for x in trans.sigma_s_scene),
                            "u_sigma_a": tuple(float(x) for x in trans.sigma_a_scene)})
        position, normals = g.vertex_buffers()
        position.bind_to_storage_buffer(0)
        normals.bind_to_storage_buffer(1)
        entry.buffer.bind_to_storage_buffer(2)
        with self.param.timed_pass("tsm_vertex_glow"):
            prog.run((count + GROUP - 1) // GROUP, 1, 1)
            ctx.memory_barrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT)
        entry.key = key
        return entry

    def _drop(self, keep: set):
        for path in [p for p in self._entries if p not in keep]:
            entry = self._entries.pop(path)
            entry.mesh.drop_vaos()
            entry.buffer.release()

    def release(self):
        self._drop(set())
        self._edges.clear()
