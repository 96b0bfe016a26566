"""Implicit prims through the scene delegate: schema attributes honoured."""

import numpy as np
from pxr import UsdGeom

from .usd_helpers import mesh_of, snapshot


def area_volume(m):
    p = m.points.astype(np.float64)[m.indices.astype(np.int64)]
    c = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return 0.5 * np.linalg.norm(c, axis=1).sum(), np.einsum("ij,ij->", p[:, 0], c) / 6


def test_sphere_area_volume_within_one_percent(stage):
    UsdGeom.Sphere.Define(stage, "/s").CreateRadiusAttr(1.5)
    area, volume = area_volume(mesh_of(snapshot(stage, strict=True), "/s"))
    assert abs(area / (4 * np.pi * 1.5 ** 2) - 1) < 0.01
    assert abs(volume / (4 / 3 * np.pi * 1.5 ** 3) - 1) < 0.01


def test_all_implicit_types_sizes_and_axes(stage):
    UsdGeom.Cube.Define(stage, "/cube").CreateSizeAttr(4.0)
    cyl = UsdGeom.Cylinder.Define(stage, "/cyl")
    cyl.CreateRadiusAttr(0.5), cyl.CreateHeightAttr(3.0), cyl.CreateAxisAttr("X")
    cone = UsdGeom.Cone.Define(stage, "/cone")
    cone.CreateRadiusAttr(1.0), cone.CreateHeightAttr(2.0), cone.CreateAxisAttr("Y")
    cap = UsdGeom.Capsule.Define(stage, "/cap")
    cap.CreateRadiusAttr(0.5), cap.CreateHeightAttr(1.0)
    plane = UsdGeom.Plane.Define(stage, "/plane")
    plane.CreateWidthAttr(2.0), plane.CreateLengthAttr(6.0), plane.CreateAxisAttr("Y")
    snap = snapshot(stage, strict=True)
    extent = {m.prim_path: m.points.max(0) - m.points.min(0) for m in snap.meshes}
    assert np.allclose(extent["/cube"], 4)
    assert np.allclose(extent["/cyl"], [3, 1, 1])
    assert np.allclose(extent["/cone"], [2, 2, 2])
    assert np.allclose(extent["/cap"], [1, 1, 2])
    assert np.allclose(extent["/plane"], [2, 0, 6])
    assert np.allclose(mesh_of(snap, "/plane").normals, [0, 1, 0])
    cone_mesh = mesh_of(snap, "/cone")
    apex = cone_mesh.points[:, 1] > 0.999
    assert apex.any() and cone_mesh.points[:, 1].min() == -1.0


def test_implicit_display_color(stage):
    s = UsdGeom.Sphere.Define(stage, "/s")
    s.CreateDisplayColorAttr([(0.2, 0.4, 0.6)])
    assert np.allclose(mesh_of(snapshot(stage, strict=True), "/s").colors, [0.2, 0.4, 0.6])
