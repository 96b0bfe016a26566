"""Implicit UsdGeom shapes (Sphere Cube Cylinder Cone Capsule Plane) → mesh geometry.

:func:`read_implicit_geometry` returns the same geometry fields as
:func:`delegate.usd.mesh.read_mesh_geometry`, tessellated by
:mod:`delegate.geometry.tessellate` from the schema attributes at the time code
(radius, size, height, axis, width, length; scene units). Display colour/opacity use the
first authored value (implicit shapes have no per-vertex topology). ``face_ids`` are all 0:
an implicit surface has no authored faces.
"""

from __future__ import annotations

import numpy as np
from pxr import UsdGeom

from ..geometry import tessellate
from .diagnostics import Diagnostics
from .mesh import FALLBACK_DISPLAY_COLOR, FALLBACK_DISPLAY_OPACITY

IMPLICIT_TYPES = ("Sphere", "Cube", "Cylinder", "Cone", "Capsule", "Plane")


def _get(prim, name, time):
    return prim.GetAttribute(name).Get(time)


def _shape(prim, time):
    kind = prim.GetTypeName()

    def get(name):
        return _get(prim, name, time)

    if kind == "Sphere":
        return tessellate.sphere(float(get("radius")))
    if kind == "Cube":
        return tessellate.cube(float(get("size")))
    if kind == "Cylinder":
        return tessellate.cylinder(float(get("radius")), float(get("height")), str(get("axis")))
    if kind == "Cone":
        return tessellate.cone(float(get("radius")), float(get("height")), str(get("axis")))
    if kind == "Capsule":
        return tessellate.capsule(float(get("radius")), float(get("height")), str(get("axis")))
    if kind == "Plane":
        return tessellate.plane(float(get("width")), float(get("length")), str(get("axis")))
    raise KeyError(kind)


def read_implicit_geometry(prim, time, diag: Diagnostics) -> dict | None:
    """Tessellated geometry fields; a non-finite or negative size is a prim data error."""
    path = str(prim.GetPath())
    for name in ("radius", "size", "height", "width", "length"):
        attr = prim.GetAttribute(name)
        value = attr.Get(time) if attr else None
        if value is not None and not (np.isfinite(value) and value >= 0):
            diag.problem(path, name, f"{value} is not a finite size >= 0")
    points, normals, tris, uvs = _shape(prim, time)
    n = len(points)
    return {
        "points": points, "normals": normals, "indices": tris,
        "colors": np.broadcast_to(_first(prim, "displayColor", time, FALLBACK_DISPLAY_COLOR),
                                  (n, 3)),
        "opacity": np.full(n, _first(prim, "displayOpacity", time, FALLBACK_DISPLAY_OPACITY)),
        "face_ids": np.zeros(len(tris), np.int32),
        "uvs": uvs,
        "double_sided": bool(UsdGeom.Gprim(prim).GetDoubleSidedAttr().Get(time)),
    }


def _first(prim, name, time, fallback):
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    value = pv.ComputeFlattened(time) if pv and pv.HasAuthoredValue() else None
    if value is None or len(value) == 0:
        return np.asarray(fallback, np.float32)
    return np.asarray(value[0], np.float32)
