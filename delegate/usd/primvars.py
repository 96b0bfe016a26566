"""Primvar reading and expansion to drawn vertices.

A :class:`VertexMap` says, for every drawn vertex, which point, face-vertex corner and
face it stands for; :func:`expand` turns a primvar of any interpolation into one value per
drawn vertex. In *vertex mode* drawn vertices are the mesh points (only constant, vertex
and varying data allowed); in *corner mode* they are the face-vertex corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import UsdGeom

from .diagnostics import Diagnostics

PER_CORNER = (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.uniform)


def vec3_values(value) -> np.ndarray | None:
    """(N,3) float64 of an array of 3-vectors (point3f[], double3[], color3f[]...: any
    role and precision), None for any other value (int, double[], a single point3f).
    The schema's declared type says nothing here: ``Get`` returns what was authored."""
    arr = np.asarray(value, np.float64) if value is not None else None
    if arr is None or arr.ndim != 2 or arr.shape[1] != 3:
        return None
    return arr


def value_kind(value) -> str:
    """A short name of an authored value's type for messages (``int``, ``DoubleArray``)."""
    return type(value).__name__


@dataclass(frozen=True)
class VertexMap:
    point_of: np.ndarray               # (D,) point index per drawn vertex
    corner_of: np.ndarray | None       # (D,) corner index, None in vertex mode
    face_of: np.ndarray | None         # (D,) face index, None in vertex mode

    @property
    def size(self) -> int:
        return len(self.point_of)


@dataclass(frozen=True)
class Primvar:
    """Flattened (de-indexed) primvar values with their interpolation."""
    name: str
    values: np.ndarray
    interpolation: str


def expected_count(interpolation: str, n_points: int, n_faces: int, n_corners: int) -> int:
    return {UsdGeom.Tokens.constant: 1, UsdGeom.Tokens.uniform: n_faces,
            UsdGeom.Tokens.vertex: n_points, UsdGeom.Tokens.varying: n_points,
            UsdGeom.Tokens.faceVarying: n_corners}.get(interpolation, -1)


def read_primvar(prim, name: str, time, dtype=np.float32) -> Primvar | None:
    """``primvars:<name>`` flattened through its indices, or None when not authored."""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    if not pv or not pv.HasAuthoredValue():
        return None
    values = pv.ComputeFlattened(time)
    if values is None:
        return None
    return Primvar(name, np.asarray(values, dtype=dtype), pv.GetInterpolation())


def check_count(pv: Primvar, counts: tuple[int, int, int], prim_path: str,
                diag: Diagnostics, fatal: bool) -> bool:
    """True when ``pv`` has the element count its interpolation needs. ``counts`` is
    (points, faces, corners). A mismatch is reported (fatal → prim skipped)."""
    want = expected_count(pv.interpolation, *counts)
    have = len(pv.values)
    if want == have or (pv.interpolation == UsdGeom.Tokens.constant and have >= 1):
        return True
    diag.problem(prim_path, _attr_name(pv.name),
                 f"{have} values for {pv.interpolation} interpolation, expected {want}",
                 recoverable=not fatal)
    return False


def _attr_name(name: str) -> str:
    return name if name == "normals" else f"primvars:{name}"


def expand(pv: Primvar, vmap: VertexMap) -> np.ndarray:
    """One value per drawn vertex (vertex mode cannot take uniform/faceVarying data)."""
    interp = pv.interpolation
    if interp == UsdGeom.Tokens.constant:
        return np.broadcast_to(pv.values[:1], (vmap.size,) + pv.values.shape[1:])
    if interp == UsdGeom.Tokens.uniform:
        return pv.values[vmap.face_of]
    if interp == UsdGeom.Tokens.faceVarying:
        return pv.values[vmap.corner_of]
    return pv.values[vmap.point_of]
