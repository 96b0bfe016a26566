"""Authoring helpers for the USD reader tests (in-memory stages only)."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, UsdGeom, UsdShade, Vt

import delegate.usd  # noqa: F401 - registers JadeTranslucent
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate


def define_mesh(stage, path, points, counts, indices, **attrs) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(points, np.float32)))
    mesh.CreateFaceVertexCountsAttr(list(map(int, counts)))
    mesh.CreateFaceVertexIndicesAttr(list(map(int, indices)))
    for name, value in attrs.items():
        mesh.GetPrim().GetAttribute(name).Set(value)
    return mesh


def quad(stage, path="/quad", z=0.0, **attrs) -> UsdGeom.Mesh:
    """Unit quad in the XY plane facing +Z (right-handed winding)."""
    pts = [[0, 0, z], [1, 0, z], [1, 1, z], [0, 1, z]]
    return define_mesh(stage, path, pts, [4], [0, 1, 2, 3], **attrs)


def two_quads(stage, path="/pair") -> UsdGeom.Mesh:
    """Two unit quads sharing an edge: 6 points, 2 faces, 8 corners."""
    pts = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]]
    return define_mesh(stage, path, pts, [4, 4], [0, 1, 4, 3, 1, 2, 5, 4])


def set_primvar(prim, name, type_name, values, interpolation, indices=None):
    pv = UsdGeom.PrimvarsAPI(prim).CreatePrimvar(name, type_name, interpolation)
    pv.Set(values)
    if indices is not None:
        pv.SetIndices(Vt.IntArray(list(indices)))
    return pv


def preview_material(stage, path, **inputs) -> UsdShade.Material:
    return _with_preview(stage, UsdShade.Material.Define(stage, path), inputs)


def _with_preview(stage, material, inputs) -> UsdShade.Material:
    """``material`` with a UsdPreviewSurface ``Preview`` on its universal output."""
    shader = UsdShade.Shader.Define(stage, f"{material.GetPath()}/Preview")
    shader.CreateIdAttr("UsdPreviewSurface")
    for name, (type_name, value) in inputs.items():
        shader.CreateInput(name, type_name).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(
        shader.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    return material


def jade_shader(stage, path, **inputs) -> UsdShade.Shader:
    shader = UsdShade.Shader.Define(stage, path)
    shader.CreateIdAttr("JadeTranslucent")
    for name, value in inputs.items():
        type_name = Sdf.ValueTypeNames.Float if name == "ior" else Sdf.ValueTypeNames.Color3f
        shader.CreateInput(name, type_name).Set(value)
    shader.CreateOutput("surface", Sdf.ValueTypeNames.Token)
    return shader


def bind(prim, material):
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def snapshot(stage, time=0.0, **settings):
    delegate = UsdSceneDelegate(stage, RenderSettings(**settings))
    try:
        return delegate.sync(time)[0]
    finally:
        delegate.close()


def mesh_of(snap, path):
    return next(m for m in snap.meshes if m.prim_path == path)


def world_triangles(mesh):
    p = mesh.points.astype(np.float64)[mesh.indices.astype(np.int64)]
    return p


def triangle_normals(mesh):
    p = world_triangles(mesh)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


GfVec3f = Gf.Vec3f


def mtlx_node(stage, path, node_id, output_type=Sdf.ValueTypeNames.Token, **inputs):
    """A MaterialX node as a UsdShade prim; inputs are (type, value) or (type, source
    output) pairs (a UsdShade.Output connects)."""
    shader = UsdShade.Shader.Define(stage, path)
    shader.CreateIdAttr(node_id)
    for name, (type_name, value) in inputs.items():
        inp = shader.CreateInput(name, type_name)
        if isinstance(value, UsdShade.Output):
            inp.ConnectToSource(value)
        else:
            inp.Set(value)
    return shader.CreateOutput("out", output_type)


def mtlx_material(stage, path, node_id="ND_standard_surface_surfaceshader", universal=None,
                  **inputs) -> UsdShade.Material:
    """A Material whose ``outputs:mtlx:surface`` is one MaterialX surface node (and,
    with ``universal``, a UsdPreviewSurface fallback with those inputs)."""
    material = UsdShade.Material.Define(stage, path)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(
        mtlx_node(stage, f"{path}/surface", node_id, **inputs))
    return material if universal is None else _with_preview(stage, material, universal)
