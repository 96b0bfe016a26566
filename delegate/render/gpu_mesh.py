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
from ..snapshot import MeshData
from .param import RenderParam

log = logging.getLogger(__name__)


def instance_block(world_from_object: np.ndarray, instances: np.ndarray | None) -> bytes:
    """std430 array of {mat4 world_from_object; mat4 normal_from_object} (column-major)."""
    mats = [world_from_object] if instances is None else [world_from_object @ m for m in instances]
    out = np.empty((len(mats), 2, 4, 4), dtype=np.float32)
    for i, m in enumerate(mats):
        nrm = np.eye(4)
        nrm[:3, :3] = np.linalg.inv(m[:3, :3]).T
        out[i, 0], out[i, 1] = m.T, nrm.T  # numpy C order of M.T == GLSL column-major M
    return out.tobytes()


class GpuMesh:
    """Buffers for one drawable mesh plus a lazily built decimated proxy for the cube pass."""

    def __init__(self, prim_path: str, prim_id: int):
        self.prim_path = prim_path
        self.prim_id = prim_id
        self.data: MeshData | None = None
        self.geometry_version = 0
        self.topology_version = 0
        self.transform_version = 0
        self._buffers: dict[str, moderngl.Buffer] = {}
        self._vaos: dict[tuple, moderngl.VertexArray] = {}
        self._proxy: tuple[moderngl.Buffer, ...] | None = None
        self._proxy_version = -1
        self._proxy_topology = -1
        self._proxy_map = None
        self._proxy_faces = None
        self._instance0 = b""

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
        if topology or dirty & (Dirty.TRANSFORM | Dirty.INSTANCER):
            block = instance_block(data.world_from_object, data.instance_transforms)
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

    # --- drawing -------------------------------------------------------------------
    def draw(self, program: moderngl.Program, instances: int = 1, proxy: bool = False):
        """Draw ``instances`` × this mesh's instance count with ``program``."""
        key = (id(program), proxy)
        vao = self._vaos.get(key)
        if vao is None:
            pos, nrm, col, idx = self._proxy if proxy else (
                self._buffers["position"], self._buffers["normal"], self._buffers["color"],
                self._buffers["indices"])
            uv = None if proxy else self._buffers["uv"]          # the proxy has no uvs
            content = [(buf, fmt, name) for buf, fmt, name in
                       ((pos, "3f", "in_position"), (nrm, "3f", "in_normal"), (col, "4f", "in_color"),
                        (uv, "2f", "in_uv"))
                       if name in program and buf is not None]  # attributes the program kept
            vao = program.ctx.vertex_array(program, content, index_buffer=idx,
                                           index_element_size=4)
            self._vaos[key] = vao
        single = self.data.instance_count == 1
        if "u_single_instance" in program:       # glsl/include/instances.glsl
            program["u_single_instance"] = single
            for name, part in (("u_world_from_object", self._instance0[:64]),
                               ("u_normal_from_object", self._instance0[64:128])):
                if single and name in program:   # the shadow pass needs no normals
                    program[name].write(part)
        self._buffers["instances"].bind_to_storage_buffer(0)
        vao.render(moderngl.TRIANGLES, instances=instances * self.data.instance_count)

    def ensure_proxy(self, param: RenderParam, max_triangles: int) -> bool:
        """A decimated proxy for the cube pass; True if one is used.

        Decimation (fast-simplification) runs once per *topology*; each proxy vertex is
        tied to its nearest original vertex, so a deforming mesh only gathers its new
        points through that map (no re-decimation per frame)."""
        tris = len(self.data.indices)
        if max_triangles <= 0 or tris <= max_triangles:
            return False
        if self._proxy is None or self._proxy_topology != self.topology_version:
            self._build_proxy(param, max_triangles)
        elif self._proxy_version != self.geometry_version:
            points = self.data.points[self._proxy_map]
            param.upload(self._proxy[0], np.ascontiguousarray(points, np.float32).tobytes())
            normals = _vertex_normals(points, self._proxy_faces)
            param.upload(self._proxy[1], np.ascontiguousarray(normals, np.float32).tobytes())
        self._proxy_version = self.geometry_version
        return True

    def _build_proxy(self, param: RenderParam, max_triangles: int):
        from . import proxy_cache
        tris = len(self.data.indices)
        cached = proxy_cache.load(self.data.points, self.data.indices, max_triangles)
        if cached is None:
            import fast_simplification
            from scipy.spatial import cKDTree
            pts, faces = fast_simplification.simplify(
                self.data.points, self.data.indices.astype(np.int64),
                target_reduction=1.0 - max_triangles / tris)
            vertex_map = cKDTree(self.data.points).query(pts)[1]
            proxy_cache.store(self.data.points, self.data.indices, max_triangles, vertex_map,
                              faces)
        else:
            vertex_map, faces = cached
        self._proxy_map = vertex_map
        self._proxy_faces = faces
        pts = self.data.points[self._proxy_map]
        colors = np.ones((len(pts), 4), dtype=np.float32)
        self._release_proxy()
        self._proxy = tuple(param.buffer(np.ascontiguousarray(a, dtype=dt).tobytes()) for a, dt in (
            (pts, np.float32), (_vertex_normals(pts, faces), np.float32), (colors, np.float32),
            (faces, np.uint32)))
        self._proxy_topology = self.topology_version
        log.debug("%s: cube-pass proxy %d → %d triangles", self.prim_path, tris, len(faces))

    # --- internals -----------------------------------------------------------------
    @staticmethod
    def _vertex_arrays(data: MeshData) -> dict[str, np.ndarray]:
        color = np.ascontiguousarray(np.c_[data.colors, data.opacity.reshape(-1, 1)], np.float32)
        uv = data.uvs if data.uvs is not None and len(data.uvs) == len(data.points) else \
            np.zeros((len(data.points), 2), np.float32)
        return {"position": data.points, "normal": data.normals, "color": color,
                "uv": np.ascontiguousarray(uv, np.float32)}

    def _drop_vaos(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()

    def _release_proxy(self):
        if self._proxy is not None:
            for b in self._proxy:
                b.release()
            self._proxy = None
        self._drop_vaos()

    def _release_buffers(self):
        self._release_proxy()
        for b in self._buffers.values():
            b.release()
        self._buffers.clear()


def _vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (the proxy only needs them for N·L in the cube pass)."""
    p = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, f[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)
