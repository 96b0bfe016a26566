"""Render index: GPU prims by prim path, synced from a snapshot and its dirty bits.

Sync order as Hydra: state prims (materials, lights — plain snapshot data here) then
drawable prims (``GpuMesh``). Prims absent from the snapshot are finalized.
"""

from __future__ import annotations

from ..dirty import Dirty
from ..gl.param import RenderParam
from ..prims.gpu_mesh import GpuMesh
from ..snapshot import SceneSnapshot


class RenderIndex:
    def __init__(self):
        self.meshes: dict[str, GpuMesh] = {}
        self.material_versions: dict[str, int] = {}
        self._materials = {}
        self._next_prim_id = 0

    def sync(self, snapshot: SceneSnapshot, dirty: dict[str, Dirty] | None, param: RenderParam):
        """``dirty`` None means: diff by identity (every changed object counts as dirty)."""
        for path, mat in snapshot.materials.items():
            if self._materials.get(path) is not mat:
                self.material_versions[path] = self.material_versions.get(path, 0) + 1
                self._materials[path] = mat
                param.stats.synced_prims += 1
        present = set()
        for data in snapshot.meshes:
            present.add(data.prim_path)
            gpu = self.meshes.get(data.prim_path)
            if gpu is None:
                gpu = self.meshes[data.prim_path] = GpuMesh(data.prim_path, self._next_prim_id)
                self._next_prim_id += 1
                bits = Dirty.ALL
            elif dirty is None:
                bits = Dirty.CLEAN if gpu.data is data else Dirty.ALL & ~Dirty.ADDED
            else:
                bits = dirty.get(data.prim_path, Dirty.CLEAN)
                if bits == Dirty.CLEAN and gpu.data is not data:
                    bits = Dirty.ALL & ~Dirty.ADDED  # delegate gave new data without bits
            if bits != Dirty.CLEAN:
                gpu.sync(data, bits, param)
        for path in list(self.meshes):
            if path not in present:
                self.meshes.pop(path).finalize(param)

    def finalize(self, param: RenderParam):
        for gpu in self.meshes.values():
            gpu.finalize(param)
        self.meshes.clear()
