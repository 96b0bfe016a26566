"""Small prims drawn as one mesh in the light passes (the shadow atlas, the tsm capture).

A crowd of small separate prims (grapes, figures in a stadium) costs the light passes one
draw each — on llvmpipe ~50–100 µs of driver and Python per draw, whatever its size — every
time the light moves. Prims with one instance and at most BATCH_VERTICES vertices are
concatenated in world space (winding normalised, so a mirrored prim culls as its own
would) into one GpuMesh per group, rebuilt only when a member or its placement changed.
The forward pass still draws every prim itself (its material, id and AOVs are its own).
"""

from __future__ import annotations

import numpy as np

from ..dirty import Dirty
from ..snapshot import MeshData
from .gpu_mesh import GpuMesh

BATCH_VERTICES = 4096          # prims up to this many vertices are merged
MIN_BATCH = 2                  # fewer than this draw themselves


def batchable(g) -> bool:
    d = g.data
    return d.instance_transforms is None and len(d.points) <= BATCH_VERTICES


class MergedMeshes:
    """Owned by a pass; ``release`` frees the merged buffers."""

    def __init__(self, param, name: str):
        self.param = param
        self.name = name
        self._groups: dict[object, tuple[tuple, GpuMesh]] = {}

    def draws(self, prims, group_of=lambda item: 0, include=lambda g: True) -> list:
        """``prims`` items (a GpuMesh or a tuple starting with one) → the list to draw:
        merged GpuMeshes (tagged with the group's first item) for the batchable ones of each
        group, the items themselves for the rest."""
        groups: dict[object, list] = {}
        out = []
        for item in prims:
            g = item[0] if isinstance(item, tuple) else item
            if batchable(g) and include(g):
                groups.setdefault(group_of(item), []).append(item)
            else:
                out.append(item)
        keep = set()
        for group, items in groups.items():
            if len(items) < MIN_BATCH:
                out.extend(items)
                continue
            keep.add(group)
            mesh = self._merged(group, [i[0] if isinstance(i, tuple) else i for i in items])
            out.append((mesh, *items[0][1:]) if isinstance(items[0], tuple) else mesh)
        for group in [k for k in self._groups if k not in keep]:
            self._groups.pop(group)[1].finalize(self.param)
        return out

    def merged(self, mesh) -> bool:
        """Whether ``mesh`` is one of this pass's merged meshes."""
        return any(m is mesh for _, m in self._groups.values())

    def _merged(self, group, members) -> GpuMesh:
        key = tuple((g.prim_path, g.geometry_version, g.transform_version) for g in members)
        hit = self._groups.get(group)
        if hit is not None and hit[0] == key:
            return hit[1]
        mesh = hit[1] if hit is not None else GpuMesh(f"<{self.name} batch {group}>", 0)
        mesh.sync(merged_data(mesh.prim_path, [g.data for g in members]), Dirty.ALL, self.param)
        self._groups[group] = (key, mesh)
        return mesh

    def release(self):
        for _, mesh in self._groups.values():
            mesh.finalize(self.param)
        self._groups.clear()


def merged_data(path: str, datas) -> MeshData:
    """One world-space MeshData of ``datas`` (counter-clockwise fronts kept)."""
    pts, nrm, idx, first = [], [], [], 0
    for d in datas:
        m = np.asarray(d.world_from_object, np.float64)
        pts.append(np.asarray(d.points, np.float64) @ m[:3, :3].T + m[:3, 3])
        n = np.asarray(d.normals, np.float64) @ np.linalg.inv(m[:3, :3])
        nrm.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30))
        tri = np.asarray(d.indices, np.int64).reshape(-1, 3)
        if np.linalg.det(m[:3, :3]) < 0:
            tri = tri[:, ::-1]
        idx.append(tri + first)
        first += len(d.points)
    points = np.concatenate(pts)
    indices = np.concatenate(idx)
    n = len(points)
    return MeshData(path, points, np.concatenate(nrm), indices, np.ones((n, 3)), np.ones(n),
                    np.zeros(len(indices), np.int32), np.eye(4))
