"""Per-instance looks of natively instanced meshes: the material each instance binds and
the displayColor it inherits (:func:`instance_looks`), and :func:`split_instance_looks`, a
pure MeshData → MeshData rewrite into one MeshData per material, as Storm splits
instancers by material. How both work: docs/design.md § delegate/usd/instance_looks.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pxr import UsdGeom

from ..snapshot import MeshData
from .instancing import instance_proxy_paths
from .material import bound_material_path
from .mesh import FALLBACK_DISPLAY_COLOR

DISPLAY_COLOR = "displayColor"


def instance_looks(prim, time, inputs=None) -> dict:
    """``instance_materials`` / ``instance_colors`` for a prototype mesh (both None when
    every instance looks like the prototype itself); ``inputs``: the InputPolicy of
    bindings to .mtlx documents."""
    stage = prim.GetStage()
    proxies = [stage.GetPrimAtPath(p) for p in instance_proxy_paths(prim, time)]
    own = bound_material_path(prim, inputs)
    materials = tuple(bound_material_path(p, inputs) if p else own for p in proxies)
    colors = None
    if not UsdGeom.PrimvarsAPI(prim).HasPrimvar(DISPLAY_COLOR) or not \
            UsdGeom.PrimvarsAPI(prim).GetPrimvar(DISPLAY_COLOR).HasAuthoredValue():
        inherited = [_inherited_color(p, time) for p in proxies]
        if any(c is not None for c in inherited):
            colors = np.array([FALLBACK_DISPLAY_COLOR if c is None else c for c in inherited],
                              np.float32).reshape(-1, 3)
    return {"instance_materials": None if all(m == own for m in materials) else materials,
            "instance_colors": colors}


def _inherited_color(proxy, time):
    if not proxy:
        return None
    pv = UsdGeom.PrimvarsAPI(proxy).FindPrimvarWithInheritance(DISPLAY_COLOR)
    value = pv.ComputeFlattened(time) if pv and pv.HasAuthoredValue() else None
    if value is None or len(value) == 0:
        return None
    return tuple(float(c) for c in value[0])


def same_looks(a: MeshData, fields: dict) -> bool:
    """True when ``fields`` (instance_looks' result) equals ``a``'s."""
    colors = fields["instance_colors"]
    same_colors = (a.instance_colors is None and colors is None) or (
        a.instance_colors is not None and colors is not None
        and np.array_equal(a.instance_colors, colors))
    return same_colors and a.instance_materials == fields["instance_materials"]


def split_instance_looks(mesh: MeshData) -> tuple[MeshData, ...]:
    """``mesh`` itself when its instances share its material, else one MeshData per
    material: the group with the mesh's own binding keeps its path, the others are
    ``<mesh path>[<material path>]``."""
    if mesh.instance_materials is None or mesh.instance_transforms is None:
        return (mesh,)
    materials = np.array([m or "" for m in mesh.instance_materials], dtype=object)
    parts = []
    for material in dict.fromkeys(materials):
        chosen = np.flatnonzero(materials == material)
        suffix = "" if (material or None) == mesh.material_path else f"[{material}]"
        parts.append(dataclasses.replace(
            mesh, prim_path=mesh.prim_path + suffix, material_path=material or None,
            instance_transforms=mesh.instance_transforms[chosen], instance_materials=None,
            instance_colors=None if mesh.instance_colors is None else mesh.instance_colors[chosen],
            material_subsets=tuple(dataclasses.replace(s, prim_path=s.prim_path + suffix)
                                   for s in mesh.material_subsets)))
    return tuple(parts)
