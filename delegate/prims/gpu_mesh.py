"""GPU mesh prim: vertex/index/instance buffers of one MeshData (hdEmbree lifecycle).

``sync(data, dirty, param)`` uploads only what the dirty bits name; ``finalize(param)``
frees the GL objects (never ``__del__``). The render index calls both. Versions let the
passes' caches tell whether geometry or placement changed since they last ran.
"""

from __future__ import annotations

import logging

import moderngl
import numpy as np

from ..dirty import Dirty
from ..geometry.measure import mean_chord
from ..gl.bindings import Ssbo
from ..gl.param import RenderParam
from ..snapshot import MeshData
from .proxy import MeshProxy

log = logging.getLogger(__name__)


def instance_block(world_from_object: np.ndarray, instances: np.ndarray | None,
                   colors: np.ndarray | None = None) -> bytes:
    """std430 array of {mat4 world_from_object; mat4 normal_from_object} (column-major);
    column 3 of the normal matrix carries a per-instance colour (common.glsl)."""
    mats = [world_from_object] if instances is None else [world_from_object @ m for m in instances]
    out = np.empty((len(mats), 2, 4, 4), dtype=np.float32)
    for i, m in enumerate(mats):
        nrm = np.zeros((4, 4))
        nrm[:3, :3] = np.linalg.inv(m[:3, :3]).T
        if colors is not None:
            nrm[:3, 3], nrm[3, 3] = colors[i], 1.0
        out[i, 0], out[i, 1] = m.T, nrm.T  # numpy C order of M.T == GLSL column-major M
    return out.tobytes()


class GpuMesh:
    """Buffers for one drawable mesh plus lazily built decimated proxies (cube and shadow
    passes, render/proxy.py)."""

    def __init__(self, prim_path: str, prim_id: int):
        self.prim_path = prim_path
        self.prim_id = prim_id
        self.data: MeshData | None = None
        self.geometry_version = 0
        self.topology_version = 0
        self.transform_version = 0
        self._buffers: dict[str, moderngl.Buffer] = {}
        self._vaos: dict[tuple, moderngl.VertexArray] = {}
        self._proxies: dict[int, MeshProxy] = {}   # triangle budget → decimated level
        self._instance0 = b""
        self._chord = (None, 0.0)                   # (versions, mean chord)

    # --- lifecycle -----------------------------------------------------------------
    def sync(self, data: MeshData, dirty: Dirty, param: RenderParam):
        prev, self.data = self.data, data
        topology = prev is None or bool(dirty & (Dirty.TOPOLOGY | Dirty.ADDED)) or \
            prev.points.shape != data.points.shape or prev.indices.shape != data.indices.shape
        if topology:
            self._release_buffers()
            for name, arr in self._vertex_arrays(data).items():
                self._buffers[name] = param.buffer(arr.tobytes())
            self._buffers["indices"] = param.buffer(data.indices.tobytes())
            self.geometry_version += 1
            self.topology_version += 1
        else:
            changed = {"position": bool(dirty & Dirty.POINTS),
                       "normal": bool(dirty & (Dirty.POINTS | Dirty.NORMALS)),
                       "color": bool(dirty & Dirty.PRIMVARS), "uv": bool(dirty & Dirty.PRIMVARS)}
            arrays = self._vertex_arrays(data)
            for name, flag in changed.items():
                if flag:
                    param.upload(self._buffers[name], arrays[name].tobytes())
            if any(changed.values()):
                self.geometry_version += 1
        if topology or dirty & (Dirty.TRANSFORM | Dirty.INSTANCER | Dirty.PRIMVARS):
            block = instance_block(data.world_from_object, data.instance_transforms,
                                   data.instance_colors)
            self._instance0 = block[:128]        # the first instance's two mat4s
            old = self._buffers.get("instances")
            if old is not None and old.size == len(block):
                param.upload(old, block)
            else:
                if old is not None:
                    old.release()
                self._buffers["instances"] = param.buffer(block)
                self._drop_vaos()
            self.transform_version += 1
        param.stats.synced_prims += 1

    def finalize(self, param: RenderParam | None = None):
        self._release_buffers()

    def mean_chord(self) -> float:
        """4V/S of the (first instance's) closed surface in world units; 0 for a
        double-sided (open) mesh (geometry/measure.py). Cached per geometry and placement."""
        key = (self.geometry_version, self.transform_version)
        if self._chord[0] != key:
            d = self.data
            self._chord = (key, 0.0 if d.double_sided else
                           mean_chord(d.points, d.indices, self.first_instance_world()))
        return self._chord[1]

    def first_instance_world(self) -> np.ndarray:
        """world_from_object of the first instance (4×4)."""
        d = self.data
        return d.world_from_object if d.instance_transforms is None else \
            d.world_from_object @ d.instance_transforms[0]

    # --- drawing -------------------------------------------------------------------
    def first_instance_matrices(self) -> tuple[bytes, bytes]:
        """world_from_object and the normal matrix of the first instance (mat4 bytes)."""
        return self._instance0[:64], self._instance0[64:128]

    def vertex_buffers(self) -> tuple[moderngl.Buffer, moderngl.Buffer]:
        """The position and normal buffers (3 float32 per vertex each)."""
        return self._buffers["position"], self._buffers["normal"]

    def draw(self, program: moderngl.Program, instances: int = 1, proxy: int = 0,
             glow: tuple = ()):
        """Draw ``instances`` × this mesh's instance count with ``program``; ``proxy``: the
        triangle budget of a decimated level (``ensure_proxy`` first), 0 = the mesh;
        ``glow``: (per capture slot k the per-vertex tsm glow buffer, for ``in_tsm_glow<k>``;
        the summed pair, for ``in_tsm_bounce_all`` / ``in_tsm_dome``): passes/
        tsm_vertex_glow.py."""
        slots, combined = glow if glow else ((), None)
        key = (id(program), proxy, tuple(id(b) for b in slots), id(combined))
        vao = self._vaos.get(key)
        if vao is None:
            pos, nrm, col, idx = self._proxies[proxy].buffers if proxy else (
                self._buffers["position"], self._buffers["normal"], self._buffers["color"],
                self._buffers["indices"])
            uv = None if proxy else self._buffers["uv"]          # proxies have no uvs
            content = [(buf, fmt, name) for buf, fmt, name in
                       ((pos, "3f", "in_position"), (nrm, "3f", "in_normal"), (col, "4f", "in_color"),
                        (uv, "2f", "in_uv"))
                       if name in program and buf is not None]  # attributes the program kept
            if combined is not None:
                content += [(b, "4f 4x4", f"in_tsm_glow{k}") for k, b in enumerate(slots)
                            if f"in_tsm_glow{k}" in program]
                sums = [n for n in ("in_tsm_bounce_all", "in_tsm_dome", "in_tsm_rsm")]
                kept = [n for n in sums if n in program]      # the others compiled out
                if kept:
                    content.append((combined, " ".join("4f" if n in kept else "4x4"
                                                       for n in sums), *kept))
            vao = program.ctx.vertex_array(program, content, index_buffer=idx,
                                           index_element_size=4)
            self._vaos[key] = vao
        single = self.data.instance_count == 1
        flag = program.get("u_single_instance", None)   # (``in`` walks every member)
        if flag is not None:                     # glsl/include/instances.glsl
            flag.value = single
            for name, part in (("u_world_from_object", self._instance0[:64]),
                               ("u_normal_from_object", self._instance0[64:128])):
                member = program.get(name, None) if single else None
                if member is not None:           # the shadow pass needs no normals
                    member.write(part)
        self._buffers["instances"].bind_to_storage_buffer(Ssbo.INSTANCES)
        vao.render(moderngl.TRIANGLES, instances=instances * self.data.instance_count)

    def ensure_proxy(self, param: RenderParam, max_triangles: int) -> MeshProxy | None:
        """The decimated level of ``max_triangles`` (render/proxy.py), up to date with the
        points; None when the mesh is not above the budget (or the budget is 0)."""
        if max_triangles <= 0 or len(self.data.indices) <= max_triangles:
            return None
        level = self._proxies.get(max_triangles)
        if level is None:
            level = self._proxies[max_triangles] = MeshProxy(max_triangles)
        if level.buffers is None or level.topology != self.topology_version:
            self._drop_vaos()
        return level.ensure(self, param)

    # --- internals -----------------------------------------------------------------
    @staticmethod
    def _vertex_arrays(data: MeshData) -> dict[str, np.ndarray]:
        color = np.ascontiguousarray(np.c_[data.colors, data.opacity.reshape(-1, 1)], np.float32)
        uv = data.uvs if data.uvs is not None and len(data.uvs) == len(data.points) else \
            np.zeros((len(data.points), 2), np.float32)
        return {"position": data.points, "normal": data.normals, "color": color,
                "uv": np.ascontiguousarray(uv, np.float32)}

    def drop_vaos(self):
        """Forget the vertex arrays (a buffer they name is about to be released)."""
        self._drop_vaos()

    def _drop_vaos(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()

    def _release_proxy(self):
        for level in self._proxies.values():
            level.release()
        self._proxies.clear()
        self._drop_vaos()

    def _release_buffers(self):
        self._release_proxy()
        for b in self._buffers.values():
            b.release()
        self._buffers.clear()

