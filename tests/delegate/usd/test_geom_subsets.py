"""materialBind GeomSubsets: each subset drawn as its own mesh with its own material."""

import numpy as np
from pxr import Sdf, UsdGeom, UsdShade

from delegate.dirty import Dirty
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate

from .usd_helpers import bind, mesh_of, preview_material, snapshot, two_quads

RED = {"diffuseColor": (Sdf.ValueTypeNames.Color3f, (1.0, 0.0, 0.0))}
BLUE = {"diffuseColor": (Sdf.ValueTypeNames.Color3f, (0.0, 0.0, 1.0))}


def subset_pair(stage):
    """Two quads bound to /Looks/red; face 1 in a materialBind subset bound to /Looks/blue."""
    mesh = two_quads(stage)
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/red", **RED))
    subset = UsdGeom.Subset.CreateGeomSubset(mesh, "right", UsdGeom.Tokens.face, [1],
                                             UsdShade.Tokens.materialBind)
    bind(subset.GetPrim(), preview_material(stage, "/Looks/blue", **BLUE))
    return mesh, subset


def test_subset_faces_draw_with_the_subset_material(stage):
    subset_pair(stage)
    snap = snapshot(stage, strict=True)
    whole, right = mesh_of(snap, "/pair"), mesh_of(snap, "/pair/right")
    assert (whole.material_path, right.material_path) == ("/Looks/red", "/Looks/blue")
    assert set(whole.face_ids.tolist()) == {0} and set(right.face_ids.tolist()) == {1}
    assert len(whole.indices) == len(right.indices) == 2 and len(right.points) == 4
    assert np.allclose(right.points[:, 0].min(), 1.0)           # the right-hand quad
    assert snap.material_of(right).surface.diffuse_color == (0.0, 0.0, 1.0)


def test_subset_without_binding_inherits_and_full_cover_leaves_no_remainder(stage):
    mesh = two_quads(stage)
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/red", **RED))
    for name, face in (("a", 0), ("b", 1)):
        UsdGeom.Subset.CreateGeomSubset(mesh, name, UsdGeom.Tokens.face, [face],
                                        UsdShade.Tokens.materialBind)
    snap = snapshot(stage, strict=True)
    assert [(m.prim_path, m.material_path) for m in snap.meshes] == \
        [("/pair/a", "/Looks/red"), ("/pair/b", "/Looks/red")]


def test_subset_binding_edit_dirties_the_subset_draw(stage):
    _, subset = subset_pair(stage)
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    delegate.sync(0.0)
    UsdShade.MaterialBindingAPI(subset.GetPrim()).Bind(UsdShade.Material.Get(stage, "/Looks/red"))
    snap, dirty = delegate.sync(0.0)
    delegate.close()
    assert mesh_of(snap, "/pair/right").material_path == "/Looks/red"
    assert dirty["/pair/right"] & Dirty.MATERIAL_BINDING
    assert "/Looks/blue" not in snap.materials
