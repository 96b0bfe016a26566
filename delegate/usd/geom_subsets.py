"""``materialBind`` GeomSubsets: faces of one mesh drawn with their own material.

Reading (:func:`read_material_subsets`): the face GeomSubsets of the ``materialBind``
family, each with the material ``ComputeBoundMaterial`` gives the subset (a subset
without its own binding inherits the mesh's). Indices of no drawn face match nothing.

Drawing (:func:`split_material_subsets`, a pure MeshData → MeshData rewrite): one
MeshData per subset, at the GeomSubset's prim path, holding the triangles whose authored
face is in the subset (vertices compacted); the faces in no subset stay at the mesh's own
path with the mesh's material. This is Storm's draw item per subset, leaving the draw
stage unchanged. A face listed by two subsets is drawn by the first only.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pxr import UsdGeom, UsdShade

from ..snapshot import MaterialSubset, MeshData
from .material import bound_material_path

MATERIAL_BIND_FAMILY = UsdShade.Tokens.materialBind


def read_material_subsets(prim, time, inputs=None) -> tuple[MaterialSubset, ...]:
    """The mesh's materialBind face subsets (empty for a mesh without any); ``inputs``:
    the InputPolicy of bindings to .mtlx documents."""
    subsets = UsdGeom.Subset.GetGeomSubsets(UsdGeom.Imageable(prim), UsdGeom.Tokens.face,
                                            MATERIAL_BIND_FAMILY)
    out = []
    for subset in subsets:
        faces = np.asarray(subset.GetIndicesAttr().Get(time) or [], np.int64)
        out.append(MaterialSubset(str(subset.GetPath()), bound_material_path(subset.GetPrim(), inputs),
                                  tuple(int(f) for f in faces)))
    return tuple(out)


def split_material_subsets(mesh: MeshData) -> tuple[MeshData, ...]:
    """``mesh`` itself when it has no subsets, else one MeshData per non-empty subset
    plus the remainder at the mesh's path (when any face is in no subset)."""
    if not mesh.material_subsets:
        return (mesh,)
    taken = np.zeros(len(mesh.face_ids), bool)
    parts = []
    for subset in mesh.material_subsets:
        mine = np.isin(mesh.face_ids, np.asarray(subset.faces, np.int64)) & ~taken
        taken |= mine
        if mine.any():
            parts.append(_part(mesh, mine, subset.prim_path, subset.material_path))
    if not taken.all():
        parts.append(_part(mesh, ~taken, mesh.prim_path, mesh.material_path))
    return tuple(parts)


def _part(mesh: MeshData, triangles: np.ndarray, prim_path: str, material_path) -> MeshData:
    """The chosen triangles of ``mesh`` with only the vertices they use."""
    indices = mesh.indices[triangles]
    used, local = np.unique(indices, return_inverse=True)
    return dataclasses.replace(
        mesh, prim_path=prim_path, material_path=material_path, material_subsets=(),
        points=mesh.points[used], normals=mesh.normals[used], colors=mesh.colors[used],
        opacity=mesh.opacity[used], uvs=None if mesh.uvs is None else mesh.uvs[used],
        indices=local.reshape(-1, 3), face_ids=mesh.face_ids[triangles])
