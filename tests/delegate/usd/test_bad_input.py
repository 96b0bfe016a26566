"""Bad mesh data: strict raises PrimDataError naming the prim; default skips with one warning."""

import logging

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, Vt

from delegate.errors import PrimDataError

from .usd_helpers import define_mesh, mesh_of, quad, snapshot

NAN = float("nan")


def nan_points(stage):
    define_mesh(stage, "/World/bunny", [[0, 0, 0], [NAN, 0, 0], [1, NAN, NAN], [0, 1, 0]],
                [4], [0, 1, 2, 3])


def out_of_range(stage):
    define_mesh(stage, "/World/bunny", [[0, 0, 0], [1, 0, 0], [1, 1, 0]], [3], [0, 1, 7])


def bad_counts(stage):
    define_mesh(stage, "/World/bunny", [[0, 0, 0], [1, 0, 0], [1, 1, 0]], [3, 3], [0, 1, 2])


def bad_normals(stage):
    quad(stage, "/World/bunny").CreateNormalsAttr([(0, 0, 1)] * 3)


def int_points(stage):
    """points authored as int[] (usd-wg pointsTypes.usda): USD returns what was authored,
    whatever the schema declares."""
    quad(stage, "/World/bunny")
    prim_spec = stage.GetRootLayer().GetPrimAtPath("/World/bunny")
    prim_spec.RemoveProperty(prim_spec.attributes["points"])
    spec = Sdf.AttributeSpec(prim_spec, "points", Sdf.ValueTypeNames.IntArray)
    spec.default = Vt.IntArray([0, 4, 6, 0, 6, 2])


def singular_transform(stage):
    """weird_matrix_transform.usda's matrix: its 3×3 part has rank 2."""
    quad(stage, "/World/bunny")
    UsdGeom.Xformable(stage.GetPrimAtPath("/World/bunny")).AddTransformOp().Set(
        Gf.Matrix4d(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 1))


CASES = [(nan_points, "points", "3 NaN values"), (out_of_range, "faceVertexIndices", "out of range"),
         (bad_counts, "faceVertexCounts", "sum"), (bad_normals, "normals", "expected 4"),
         (int_points, "points", "authored as IntArray, expected point3f[]"),
         (singular_transform, "xformOp", "singular (3×3 part of rank 2")]


@pytest.mark.parametrize("author,attribute,reason", CASES, ids=[c[0].__name__ for c in CASES])
def test_strict_raises_naming_prim_and_attribute(stage, author, attribute, reason):
    author(stage)
    with pytest.raises(PrimDataError) as info:
        snapshot(stage, strict=True)
    assert f"</World/bunny>.{attribute}:" in str(info.value) and reason in str(info.value)
    assert info.value.prim_path == "/World/bunny"


@pytest.mark.parametrize("author,attribute,reason", CASES, ids=[c[0].__name__ for c in CASES])
def test_default_skips_prim_with_one_warning(stage, caplog, author, attribute, reason):
    author(stage)
    quad(stage, "/World/good")
    with caplog.at_level(logging.WARNING, "hdjade.usd"):
        snap = snapshot(stage)
    assert [m.prim_path for m in snap.meshes] == ["/World/good"]
    assert len(snap.warnings) == 1 and "/World/bunny" in snap.warnings[0]
    assert len([r for r in caplog.records if "/World/bunny" in r.getMessage()]) == 1


def test_degenerate_faces_dropped(stage):
    pts = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [3, 0, 0]]
    define_mesh(stage, "/m", pts, [4, 3, 2], [0, 1, 2, 3, 1, 4, 5, 0, 1])   # collinear, 2-gon
    with pytest.raises(PrimDataError, match="</m>.faceVertexIndices: 2 degenerate"):
        snapshot(stage, strict=True)
    snap = snapshot(stage)
    m = mesh_of(snap, "/m")
    assert set(m.face_ids.tolist()) == {0} and len(snap.warnings) == 1
    assert np.isfinite(m.points).all()


def test_bad_primvar_is_ignored_not_fatal(stage):
    mesh = quad(stage, "/q")
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set([(1, 0, 0)] * 3)
    snap = snapshot(stage)
    assert np.allclose(mesh_of(snap, "/q").colors, 0.5) and len(snap.warnings) == 1
