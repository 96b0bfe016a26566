"""Per-instance looks of native instances (delegate/usd/instance_looks.py): a layout of
1,000 instanced models whose instance prims bind MaterialX materials (white, grey, red,
green, blue) or a displayColor-reading one with a per-instance ``primvars:displayColor``
— the case where every teapot once drew the prototype's fallback colour."""

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdShade, Vt

from delegate.api import StageRenderer
from delegate.geometry.camera_math import look_at
from tests.conftest import shared_asset

from .usd_helpers import mtlx_material, mtlx_node, snapshot

C3, F = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float
PALETTE = {"white": (1.0, 1.0, 1.0), "grey": (0.3, 0.3, 0.3), "red": (0.9, 0.05, 0.05),
           "green": (0.05, 0.9, 0.05), "blue": (0.05, 0.05, 0.9)}
COLUMNS, ROWS = 40, 25                                      # 1,000 instances


def layout(stage, asset: str | None = None):
    """``/Layout/i_<n>``: instanceable references to one model (a unit box, or ``asset``),
    on a grid in the XZ plane; instance n binds PALETTE[n % 6] or, for n % 6 == 5, the
    displayColor material with its own colour. Returns {instance path: expected rgb}."""
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    looks = {}
    for name, rgb in PALETTE.items():
        looks[name] = mtlx_material(stage, f"/Looks/{name}", specular=(F, 0.0),
                                    base_color=(C3, rgb))       # no highlight: pure diffuse
    cd = mtlx_node(stage, "/Looks/byPrimvar/cd", "ND_geompropvalue_color3", C3,
                   geomprop=(Sdf.ValueTypeNames.String, "displayColor"))
    looks["primvar"] = mtlx_material(stage, "/Looks/byPrimvar", specular=(F, 0.0),
                                     base_color=(C3, cd))
    if asset is None:                           # a class: drawn only through the instances
        stage.CreateClassPrim("/Model")
        UsdGeom.Cube.Define(stage, "/Model/box").CreateSizeAttr(0.8)
    rng, expected = np.random.default_rng(7), {}
    names = list(PALETTE) + ["primvar"]
    for n in range(COLUMNS * ROWS):
        inst = UsdGeom.Xform.Define(stage, f"/Layout/i_{n}")
        inst.GetPrim().GetReferences().AddReference(asset or "", "/Model" if asset is None else
                                                    Sdf.Path())
        inst.GetPrim().SetInstanceable(True)
        inst.AddTranslateOp().Set(Gf.Vec3d(n % COLUMNS - COLUMNS / 2 + 0.5, 0,
                                           n // COLUMNS - ROWS / 2 + 0.5))
        look = names[n % len(names)]
        UsdShade.MaterialBindingAPI.Apply(inst.GetPrim()).Bind(looks[look])
        rgb = PALETTE.get(look)
        if rgb is None:
            rgb = tuple(float(c) for c in rng.uniform(0.1, 1.0, 3))
            UsdGeom.PrimvarsAPI(inst).CreatePrimvar(
                "displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.constant).Set(
                Vt.Vec3fArray([Gf.Vec3f(*rgb)]))
        expected[f"/Layout/i_{n}"] = rgb
    return expected


def test_every_instance_gets_its_own_material_and_colour(stage):
    expected = layout(stage)
    snap = snapshot(stage, strict=True)
    parts = [m for m in snap.meshes if m.instance_transforms is not None]
    assert sorted(len(p.instance_transforms) for p in parts) == [166] * 2 + [167] * 4
    by_material = {p.material_path: p for p in parts}
    assert set(by_material) == {f"/Looks/{n}" for n in (*PALETTE, "byPrimvar")}
    assert snap.materials["/Looks/red"].surface.diffuse_color == pytest.approx(PALETTE["red"])
    assert snap.materials["/Looks/byPrimvar"].surface.diffuse_from_display_color
    primvar = by_material["/Looks/byPrimvar"]
    centres = primvar.instance_transforms[:, :3, 3]
    for centre, color in zip(centres, primvar.instance_colors):
        n = int(round(centre[0] + COLUMNS / 2 - 0.5) + COLUMNS * round(centre[2] + ROWS / 2 - 0.5))
        assert tuple(color) == pytest.approx(expected[f"/Layout/i_{n}"], abs=1e-6)


def test_layout_renders_each_instance_in_its_colour(stage, ctx):
    """Top view, one instance per 6×6-px cell: the centre pixel's chromaticity is the
    instance's colour (white/grey told apart by brightness)."""
    expected = layout(stage)
    cam = UsdGeom.Camera.Define(stage, "/cam")
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(COLUMNS * 10.0)
    cam.CreateVerticalApertureAttr(ROWS * 10.0)
    cam.AddTransformOp().Set(Gf.Matrix4d(look_at([0, 50, 0], [0, 0, 0], [0, 0, -1]).T.tolist()))
    with StageRenderer(stage, "/cam", ctx=ctx, width=COLUMNS * 6, height=ROWS * 6,
                       pixel_samples=1, shadow_map_size=128, cube_face_size=8) as r:
        rgb = r.render(0.0).aovs["color"][..., :3]
    bad = []
    for n in range(COLUMNS * ROWS):
        px = rgb[(n // COLUMNS) * 6 + 3, (n % COLUMNS) * 6 + 3]     # image up = −Z
        want = np.asarray(expected[f"/Layout/i_{n}"])
        chroma, want_chroma = px / px.sum(), want / want.sum()
        if np.abs(chroma - want_chroma).max() > 0.02:
            bad.append((n, px, want))
    assert bad == []
    white, grey = (rgb[3, i * 6 + 3].mean() for i in (0, 1))
    assert white / grey == pytest.approx(1.0 / 0.3, rel=0.02)


def test_real_teapot_layout_reads_per_instance_looks(stage):
    teapot = shared_asset("usd-wg-assets/test_assets/_common/teapot.usda")
    expected = layout(stage, str(teapot))
    snap = snapshot(stage)
    parts = [m for m in snap.meshes if m.instance_transforms is not None]
    assert sum(len(p.instance_transforms) for p in parts) == len(expected) == 1000
    assert len({p.material_path for p in parts}) == 6


def test_editing_an_instance_binding_or_colour_updates_its_look(stage):
    from delegate.settings import RenderSettings
    from delegate.usd.scene_delegate import UsdSceneDelegate
    layout(stage)
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    try:
        counts = {m.material_path: len(m.instance_transforms) for m in delegate.sync(0)[0].meshes}
        inst = stage.GetPrimAtPath("/Layout/i_0")                    # white → blue
        UsdShade.MaterialBindingAPI(inst).Bind(UsdShade.Material.Get(stage, "/Looks/blue"))
        snap, dirty = delegate.sync(0)
        after = {m.material_path: len(m.instance_transforms) for m in snap.meshes}
        assert after["/Looks/white"] == counts["/Looks/white"] - 1
        assert after["/Looks/blue"] == counts["/Looks/blue"] + 1
        assert any(p.endswith(("[/Looks/blue]", "[/Looks/white]")) for p in dirty)
        UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Layout/i_5")).GetPrimvar("displayColor").Set(
            Vt.Vec3fArray([Gf.Vec3f(0.0, 0.0, 1.0)]))
        primvar = next(m for m in delegate.sync(0)[0].meshes
                       if m.material_path == "/Looks/byPrimvar")
        x = primvar.instance_transforms[:, 0, 3]
        assert tuple(primvar.instance_colors[np.argmin(np.abs(x - (5 - COLUMNS / 2 + 0.5)) +
                                                      np.abs(primvar.instance_transforms[:, 2, 3]
                                                             - (0 - ROWS / 2 + 0.5)))]) == \
            (0.0, 0.0, 1.0)
    finally:
        delegate.close()
