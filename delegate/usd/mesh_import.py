"""Mesh files (PLY/OBJ/STL/… via trimesh) → a self-contained USD stage.

The stage has ``/World`` (default prim) holding the mesh (vertex normals authored,
``subdivisionScheme = none``), an optional translucent material from
:mod:`delegate.shading.presets`, a ``main_cam`` that frames it and a normalized distant
light. Called by the CLI's import subcommand.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdLux, Vt

from ..errors import StageOpenError
from .authoring import author_translucent_material
from .framing import framing_camera

log = logging.getLogger("hdjade.usd")

LIGHT_IRRADIANCE = 3.0         # E of the key light (normalize on), stage light units
LIGHT_ELEVATION_DEG = 45.0


def import_mesh(mesh_file: str, usd_out: str, preset=None, *, meters_per_unit: float = 0.01,
                up_axis: str = "Y", prim_name: str = "mesh", aspect: float = 1.5) -> str:
    """Write ``usd_out`` from ``mesh_file``; returns the mesh prim path.

    ``meters_per_unit`` states the mesh file's unit (0.01: centimetres, USD's default).
    ``preset``: a preset name / values for :func:`author_translucent_material`, or None."""
    mesh = _load(mesh_file)
    stage = Usd.Stage.CreateNew(str(usd_out))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis.upper() == "Y" else UsdGeom.Tokens.z)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    mesh_path = f"/World/{prim_name}"
    author_mesh(stage, mesh_path, mesh)
    if preset is not None:
        author_translucent_material(stage, "/World/Looks/Translucent", preset, bind_to=[mesh_path])
    lo, hi = mesh.bounds
    _author_camera(stage, "/World/main_cam", framing_camera(lo, hi, up_axis, aspect))
    _author_light(stage, "/World/key_light", up_axis)
    stage.GetRootLayer().Save()
    log.info("wrote %s (%d triangles) from %s", usd_out, len(mesh.faces), mesh_file)
    return mesh_path


def _load(mesh_file: str):
    import trimesh
    if not Path(mesh_file).is_file():
        raise StageOpenError(str(mesh_file), "no such file")
    try:
        mesh = trimesh.load(str(mesh_file), force="mesh", process=True)
    except Exception as e:  # trimesh raises many types; wrap once at the boundary
        raise StageOpenError(str(mesh_file), f"cannot read mesh: {e}") from e
    if len(mesh.faces) == 0:
        raise StageOpenError(str(mesh_file), "mesh has no faces")
    return mesh


def author_mesh(stage, path, mesh):
    """Author a trimesh mesh as a UsdGeom.Mesh at ``path`` (triangles, vertex normals,
    ``subdivisionScheme = none``, extent); returns the UsdGeom.Mesh."""
    usd_mesh = UsdGeom.Mesh.Define(stage, path)
    points = np.asarray(mesh.vertices, np.float32)
    usd_mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
    usd_mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(
        np.full(len(mesh.faces), 3, np.int32)))
    usd_mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(
        np.asarray(mesh.faces, np.int32).ravel()))
    usd_mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(mesh.vertex_normals, np.float32)))
    usd_mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    usd_mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    usd_mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack([points.min(0), points.max(0)])))
    return usd_mesh


def _author_camera(stage, path, cam):
    """CameraData (scene units) → a UsdGeom.Camera (tenths of a scene unit)."""
    usd_cam = UsdGeom.Camera.Define(stage, path)
    usd_cam.CreateFocalLengthAttr(cam.focal_length * 10.0)
    usd_cam.CreateHorizontalApertureAttr(cam.horizontal_aperture * 10.0)
    usd_cam.CreateVerticalApertureAttr(cam.vertical_aperture * 10.0)
    usd_cam.CreateClippingRangeAttr(Gf.Vec2f(float(cam.near), float(cam.far)))
    usd_cam.AddTransformOp().Set(Gf.Matrix4d(cam.world_from_camera.T.tolist()))


def _author_light(stage, path, up_axis):
    light = UsdLux.DistantLight.Define(stage, path)
    light.CreateIntensityAttr(LIGHT_IRRADIANCE)
    light.CreateNormalizeAttr(True)
    tilt = -LIGHT_ELEVATION_DEG if up_axis.upper() == "Y" else 90.0 - LIGHT_ELEVATION_DEG
    xf = UsdGeom.Xformable(light.GetPrim())
    xf.AddRotateXYZOp().Set(Gf.Vec3f(tilt, 30.0, 0.0) if up_axis.upper() == "Y"
                           else Gf.Vec3f(tilt, 0.0, 30.0))
    return light




_author_mesh = author_mesh   # kept: delegate/scenes.py imports the old private name
