"""Degenerate world transforms: the prim (or instance) is left out with one warning naming
it; strict mode raises PrimDataError (delegate/usd/transforms.py)."""

import numpy as np
import pytest
from pxr import Gf, UsdGeom, Vt

from delegate.errors import PrimDataError
from delegate.usd.transforms import degenerate

from ...conftest import shared_asset
from .usd_helpers import mesh_of, quad, snapshot

WEIRD = "usd-wg-assets/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda"


def test_degenerate_is_scale_invariant_and_catches_rank_deficit():
    weird = np.array(Gf.Matrix4d(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 1)).T
    tiny = np.diag([1e-6, 1e-6, 1e-6, 1.0])          # small but well shaped: kept
    flat = np.diag([1.0, 1.0, 0.0, 1.0])
    nan = np.full((4, 4), np.nan)
    assert degenerate(np.stack([weird, tiny, flat, nan, np.eye(4)])).tolist() == \
        [True, False, True, True, False]


def test_weird_matrix_asset_skips_its_mesh_with_one_warning():
    from pxr import Usd
    stage = Usd.Stage.Open(str(shared_asset(WEIRD)))
    snap = snapshot(stage, Usd.TimeCode.Default())
    assert "/World/mesh" not in [m.prim_path for m in snap.meshes]
    assert [w for w in snap.warnings if "/World/mesh" in w] == [
        ("</World/mesh>.xformOp: world transform is singular (3×3 part of rank 2: no inverse "
         "for normals); prim skipped")]
    with pytest.raises(PrimDataError) as info:
        snapshot(stage, Usd.TimeCode.Default(), strict=True)
    assert info.value.prim_path == "/World/mesh"


def test_zero_scale_instances_are_dropped_the_rest_drawn(stage):
    pi = UsdGeom.PointInstancer.Define(stage, "/pi")
    quad(stage, "/pi/protos/card")
    pi.CreatePrototypesRel().SetTargets(["/pi/protos/card"])
    pi.CreateProtoIndicesAttr([0, 0, 0])
    pi.CreatePositionsAttr(Vt.Vec3fArray([(0, 0, 0), (2, 0, 0), (4, 0, 0)]))
    pi.CreateScalesAttr(Vt.Vec3fArray([(1, 1, 1), (0, 0, 0), (1, 1, 1)]))
    snap = snapshot(stage)
    card = mesh_of(snap, "/pi/protos/card")
    assert np.allclose(card.instance_transforms[:, 0, 3], [0.0, 4.0])
    assert snap.warnings == (("</pi/protos/card>.xformOp: 1 of 3 instance transforms are "
                              "singular or non-finite; those instances dropped"),)
