"""``UsdGeom.Mesh`` → the object-space geometry fields of a :class:`MeshData`.

Contract of :func:`read_mesh_geometry`: any face counts (concave n-gons ear-clipped),
holes removed, ``orientation = leftHanded`` flipped to counter-clockwise front faces,
normals from ``primvars:normals`` (preferred) or ``normals`` in any interpolation, else
computed — smooth area-weighted per vertex unless ``subdivisionScheme`` is ``none``
(then flat per face, as Storm does). Subdivision surfaces are drawn as their cage.
``displayColor``/``displayOpacity``/``st`` in any interpolation, indexed or not. Drawn
vertices are the points when all data is per vertex, the face corners otherwise.
Bad data goes through :class:`Diagnostics` (strict → PrimDataError).
"""

from __future__ import annotations

import copy
from collections import Counter
from dataclasses import dataclass

import numpy as np
from pxr import UsdGeom

from ..geometry.normals import (
    corner_faces,
    degenerate_faces,
    newell_normals,
    normalize,
    smooth_vertex_normals,
)
from ..geometry.triangulate import triangulate
from .diagnostics import Diagnostics
from .primvars import (
    PER_CORNER,
    Primvar,
    VertexMap,
    check_count,
    expand,
    read_primvar,
    value_kind,
    vec3_values,
)
from .velocities import PointsTypeError, points_at_time

FALLBACK_DISPLAY_COLOR = (0.5, 0.5, 0.5)   # UsdImaging's gprim fallback, linear RGB
FALLBACK_DISPLAY_OPACITY = 1.0


def read_mesh_geometry(prim, time, diag: Diagnostics, deformer=None,
                       cache: TopologyCache | None = None) -> dict | None:
    """Geometry fields (points, normals, indices, colors, opacity, face_ids, uvs,
    double_sided) at ``time``, or None for an empty mesh. Raises SkipPrim/PrimDataError.
    Points honour ``velocities`` (velocities.py); ``deformer`` (skel.MeshDeformer) skins
    the authored points and normals before anything else uses them. ``cache``: a
    :class:`TopologyCache` the caller keeps per mesh; while it holds a plan, only the
    points and normals are read (see TopologyCache)."""
    mesh = UsdGeom.Mesh(prim)
    path = str(prim.GetPath())
    try:
        points = points_at_time(mesh, time)
    except PointsTypeError as e:
        diag.problem(path, "points", str(e))
    if cache is not None and cache.plan is not None:
        moved = _moved_geometry(mesh, cache.plan, points, time, deformer, diag)
        if moved is not None:
            cache.reads["points"] += 1
            return moved
    if cache is not None:
        cache.reads["topology"] += 1
    counts = _array(mesh.GetFaceVertexCountsAttr().Get(time), np.int64)
    indices = _array(mesh.GetFaceVertexIndicesAttr().Get(time), np.int64)
    if len(points) == 0 or len(counts) == 0:
        return None
    if deformer is not None:
        points = deformer.deform_points(points, diag)
    _validate_topology(path, points, counts, indices, diag)
    keep = _kept_faces(mesh, path, points, counts, indices, time, diag)
    topo = _Topology(points, counts, indices, keep)
    sign = -1.0 if mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded else 1.0
    tris, tri_faces = triangulate(points, topo.counts, topo.indices)
    if sign < 0:
        tris = tris[:, [0, 2, 1]]
    sizes = (len(points), len(counts), len(indices))
    normals = _authored_normals(mesh, time, sizes, path, diag)
    if deformer is not None:
        normals = _deformed_normals(deformer, normals, indices, len(points), diag)
    pvs = {name: _optional(prim, uv_primvar_name(prim) if name == "st" else name, time,
                           sizes, path, diag, dtype)
           for name, dtype in (("displayColor", np.float32), ("displayOpacity", np.float32),
                               ("st", np.float32))}
    flat = normals is None and mesh.GetSubdivisionSchemeAttr().Get(time) == UsdGeom.Tokens.none
    corner_mode = flat or any(pv is not None and pv.interpolation in PER_CORNER
                              for pv in (normals, *pvs.values()))
    vmap, tris = topo.vertex_map(tris, corner_mode)
    static = {
        "indices": tris,
        "colors": _color(pvs["displayColor"], vmap),
        "opacity": _opacity(pvs["displayOpacity"], vmap),
        "face_ids": topo.kept[tri_faces],
        "uvs": None if pvs["st"] is None else expand(pvs["st"], vmap).reshape(-1, 2),
        "double_sided": bool(mesh.GetDoubleSidedAttr().Get(time)),
    }
    if cache is not None:
        cache.plan = _Plan(sizes, indices, topo, vmap, sign, flat,
                           None if normals is None else normals.interpolation, static)
    return {"points": points[vmap.point_of],
            "normals": _drawn_normals(normals, vmap, topo, sign, flat), **static}


class TopologyCache:
    """What one mesh's last full read decided, kept by the scene delegate between frames.

    While ``plan`` is set, :func:`read_mesh_geometry` reads only the points and the
    authored normals (skinned when a deformer is given) and reuses the triangulation,
    the faces kept (holes, degenerate faces), the drawn-vertex map and the expanded
    displayColor/displayOpacity/st of that read — Hydra's rule that triangulation
    depends on topology only. The caller clears it (:meth:`invalidate`) whenever
    anything but points or normals changed; a read whose point count or normals
    interpolation differs from the plan's falls back to a full read by itself.
    ``reads`` counts full ("topology") and points-only ("points") reads."""

    def __init__(self):
        self.plan: _Plan | None = None
        self.reads: Counter = Counter()

    def invalidate(self):
        self.plan = None


@dataclass(frozen=True)
class _Plan:
    sizes: tuple[int, int, int]            # points, faces, face-vertex corners as authored
    indices: np.ndarray                    # authored faceVertexIndices
    topo: _Topology
    vmap: VertexMap
    sign: float
    flat: bool
    normals_interpolation: str | None      # None: normals computed from the points
    static: dict                           # fields that do not depend on the points


def _moved_geometry(mesh, plan: _Plan, points, time, deformer, diag) -> dict | None:
    """Points and normals on ``plan``'s topology, or None when the plan does not fit."""
    path = str(mesh.GetPrim().GetPath())
    if len(points) != plan.sizes[0]:
        return None
    if deformer is not None:
        points = deformer.deform_points(points, diag)
    _check_finite(path, points, diag)
    normals = _authored_normals(mesh, time, plan.sizes, path, diag)
    if deformer is not None:
        normals = _deformed_normals(deformer, normals, plan.indices, len(points), diag)
    if (None if normals is None else normals.interpolation) != plan.normals_interpolation:
        return None
    topo = plan.topo.moved(points)
    return {"points": points[plan.vmap.point_of],
            "normals": _drawn_normals(normals, plan.vmap, topo, plan.sign, plan.flat),
            **plan.static}


class _Topology:
    """The faces that survive validation, with maps back to authored faces/corners."""

    def __init__(self, points, counts, indices, keep):
        self.kept = np.flatnonzero(keep)                          # authored face ids
        self.kept_corners = np.flatnonzero(keep[corner_faces(counts)])
        self.counts = counts[keep]
        self.indices = indices[self.kept_corners]
        self.newell = newell_normals(points, self.counts, self.indices)
        self.n_points = len(points)

    def moved(self, points) -> _Topology:
        """The same faces with the Newell normals of new point positions."""
        other = copy.copy(self)
        other.newell = newell_normals(points, self.counts, self.indices)
        return other

    def vertex_map(self, tris, corner_mode: bool):
        if corner_mode:
            local_face = corner_faces(self.counts)
            return VertexMap(self.indices, self.kept_corners, self.kept[local_face]), tris
        vmap = VertexMap(np.arange(self.n_points), None, None)
        return vmap, self.indices[tris]


def uv_primvar_name(prim) -> str:
    """The uv set drawn: ``st`` when authored, else the first texCoord2f/float2 primvar
    (glTF and DCC exports name it st0, UVMap, map1...). One uv set per mesh."""
    api = UsdGeom.PrimvarsAPI(prim)
    if api.HasPrimvar("st"):
        return "st"
    for pv in api.GetPrimvarsWithAuthoredValues():
        if str(pv.GetTypeName().scalarType) in ("texCoord2f", "float2", "texCoord2d"):
            return pv.GetPrimvarName()
    return "st"


def _array(value, dtype) -> np.ndarray:
    return np.zeros(0, dtype) if value is None else np.asarray(value, dtype=dtype)


def _check_finite(path, points, diag):
    nan = int(np.isnan(points).sum())
    inf = int(np.isinf(points).sum())
    if nan or inf:
        parts = [f"{nan} NaN values"] * bool(nan) + [f"{inf} Inf values"] * bool(inf)
        diag.problem(path, "points", ", ".join(parts))


def _validate_topology(path, points, counts, indices, diag):
    _check_finite(path, points, diag)
    if (counts < 0).any():
        diag.problem(path, "faceVertexCounts", f"{int((counts < 0).sum())} negative counts")
    if counts.sum() != len(indices):
        diag.problem(path, "faceVertexCounts", f"counts sum to {int(counts.sum())} but "
                     f"faceVertexIndices has {len(indices)} entries")
    bad = (indices < 0) | (indices >= len(points))
    if bad.any():
        diag.problem(path, "faceVertexIndices", f"{int(bad.sum())} indices out of range "
                     f"[0, {len(points)})")


def _kept_faces(mesh, path, points, counts, indices, time, diag) -> np.ndarray:
    keep = np.ones(len(counts), bool)
    holes = _array(mesh.GetHoleIndicesAttr().Get(time), np.int64)
    keep[holes[(holes >= 0) & (holes < len(counts))]] = False
    degenerate = degenerate_faces(points, counts, indices) & keep
    if degenerate.all():
        diag.problem(path, "faceVertexIndices", "every face is degenerate")
    if degenerate.any():
        diag.problem(path, "faceVertexIndices",
                     f"{int(degenerate.sum())} degenerate faces (zero area or < 3 vertices)",
                     recoverable=True, consequence="those faces dropped")
    return keep & ~degenerate


def _authored_normals(mesh, time, sizes, path, diag) -> Primvar | None:
    """``primvars:normals``, else ``normals``. A value that is not an array of 3-vectors
    (int, double[], a single normal3f) is reported and the normals are computed."""
    pv = read_primvar(mesh.GetPrim(), "normals", time, np.float64)
    name, value = "primvars:normals", None if pv is None else pv.values
    if pv is None:
        attr = mesh.GetNormalsAttr()
        name, value = "normals", attr.Get(time) if attr.HasAuthoredValue() else None
        if value is None or (hasattr(value, "__len__") and len(value) == 0):
            return None
    values = vec3_values(value)
    if values is None:
        diag.problem(path, name, f"authored as {value_kind(value)}, expected normal3f[]",
                     recoverable=True, consequence="normals computed")
        return None
    interpolation = mesh.GetNormalsInterpolation() if pv is None else pv.interpolation
    pv = Primvar("normals", values.astype(np.float32), interpolation)
    check_count(pv, sizes, path, diag, fatal=True)
    return pv


def _deformed_normals(deformer, normals, face_vertex_indices, n_points, diag):
    if normals is None:
        return None
    values = deformer.deform_normals(normals.values, normals.interpolation,
                                     face_vertex_indices, n_points, diag)
    return None if values is None else Primvar(normals.name, values, normals.interpolation)


def _optional(prim, name, time, sizes, path, diag, dtype) -> Primvar | None:
    pv = read_primvar(prim, name, time, dtype)
    if pv is None or not check_count(pv, sizes, path, diag, fatal=False):
        return None
    return pv


def _drawn_normals(normals, vmap, topo, sign, flat) -> np.ndarray:
    if normals is not None:
        return normalize(expand(normals, vmap))
    if flat:
        return normalize(sign * topo.newell)[corner_faces(topo.counts)]
    smooth = smooth_vertex_normals(np.zeros((topo.n_points, 3)), topo.counts, topo.indices,
                                   sign * topo.newell)
    return smooth[vmap.point_of]


def _color(pv, vmap) -> np.ndarray:
    if pv is None:
        return np.broadcast_to(np.asarray(FALLBACK_DISPLAY_COLOR, np.float32), (vmap.size, 3))
    return expand(Primvar(pv.name, pv.values.reshape(-1, 3), pv.interpolation), vmap)


def _opacity(pv, vmap) -> np.ndarray:
    if pv is None:
        return np.full(vmap.size, FALLBACK_DISPLAY_OPACITY, np.float32)
    return expand(Primvar(pv.name, pv.values.reshape(-1), pv.interpolation), vmap)
