"""Decimated proxies of a GpuMesh, one per triangle budget: the cube pass draws one
(``proxyTriangles``), the shadow pass another where the shadow map's texel footprint
allows (``shadowProxyTriangles``, ``passes/shadow.py``).

Decimation (fast-simplification) runs once per *topology* and is cached on disk
(``proxy_cache.py``); each proxy vertex is tied to its nearest original vertex, so a
deforming mesh only gathers its new points through that map. ``error`` bounds how far
the proxy strays from the mesh (object units): the 99th percentile over up to
ERROR_SAMPLES original vertices of their distance to the proxy surface.
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger(__name__)
ERROR_SAMPLES = 4096
ERROR_NEIGHBOURS = 8          # proxy triangles searched per sample (nearest centroids)
ERROR_PERCENTILE = 99.0


class MeshProxy:
    """GL buffers (position, normal, colour, indices) of one decimated level; freed by
    ``release``."""

    def __init__(self, budget: int):
        self.budget = budget
        self.buffers: tuple | None = None
        self.vertex_map = None
        self.faces = None
        self.error = float("inf")
        self.topology = -1
        self.version = -1

    def ensure(self, mesh, param) -> MeshProxy:
        if self.buffers is None or self.topology != mesh.topology_version:
            self._build(mesh, param)
        elif self.version != mesh.geometry_version:
            points = mesh.data.points[self.vertex_map]
            param.upload(self.buffers[0], np.ascontiguousarray(points, np.float32).tobytes())
            normals = vertex_normals(points, self.faces)
            param.upload(self.buffers[1], np.ascontiguousarray(normals, np.float32).tobytes())
        self.version = mesh.geometry_version
        return self

    def _build(self, mesh, param):
        from ..geometry import disk_cache as proxy_cache
        points, indices = mesh.data.points, mesh.data.indices
        cached = proxy_cache.load(points, indices, self.budget)
        if cached is None:
            import fast_simplification
            from scipy.spatial import cKDTree
            pts, faces = fast_simplification.simplify(
                points, indices.astype(np.int64), target_reduction=1.0 - self.budget / len(indices))
            vertex_map = cKDTree(points).query(pts)[1]
            error = proxy_error(points, points[vertex_map], faces)
            proxy_cache.store(points, indices, self.budget, vertex_map, faces, error)
        else:
            vertex_map, faces, error = cached
        self.vertex_map, self.faces, self.error = vertex_map, faces, float(error)
        pts = points[vertex_map]
        colors = np.ones((len(pts), 4), dtype=np.float32)
        self.release()
        self.buffers = tuple(param.buffer(np.ascontiguousarray(a, dtype=dt).tobytes()) for a, dt in (
            (pts, np.float32), (vertex_normals(pts, faces), np.float32), (colors, np.float32),
            (faces, np.uint32)))
        self.topology = mesh.topology_version
        log.debug("%s: proxy %d → %d triangles, error %.3g", mesh.prim_path, len(indices),
                  len(faces), self.error)

    def release(self):
        if self.buffers is not None:
            for b in self.buffers:
                b.release()
            self.buffers = None


def proxy_error(points: np.ndarray, proxy_points: np.ndarray, faces: np.ndarray) -> float:
    """ERROR_PERCENTILE of the distance from sampled original vertices to the proxy."""
    from scipy.spatial import cKDTree

    from ..geometry.distance import point_triangle_distance
    if len(faces) == 0:
        return float("inf")
    step = max(1, len(points) // ERROR_SAMPLES)
    sample = np.asarray(points[::step], np.float64)
    tri = np.asarray(proxy_points, np.float64)[np.asarray(faces, np.int64)]
    k = min(ERROR_NEIGHBOURS, len(faces))
    _, near = cKDTree(tri.mean(axis=1)).query(sample, k=k)
    near = near.reshape(len(sample), k)
    d = np.stack([point_triangle_distance(sample, tri[near[:, j], 0], tri[near[:, j], 1],
                                          tri[near[:, j], 2]) for j in range(k)])
    return float(np.percentile(d.min(axis=0), ERROR_PERCENTILE))


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (the proxies only need them for N·L)."""
    p = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, f[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)
