"""usd-wg assets render in strict=off mode with plausible coverage; the warnings each
one produces are pinned here so regressions (or fixes) show up as a diff.

64 px, pixelSamples 1, shadow maps 256² (delegate/bench/gallery.py: render_asset).
"""

import numpy as np
import pytest

from delegate.bench.gallery import render_asset
from delegate.io.texture_image import read_texture_image

from ...conftest import shared_asset

WG = "usd-wg-assets/"
MIN_COVERAGE, MAX_COVERAGE = 0.02, 0.98
DEGENERATE = ("</vehicleVariant/tractorFullAsset/tractor/geo/{}>.faceVertexIndices: {} degenerate "
              "faces (zero area or < 3 vertices); those faces dropped")
PINNED_WARNINGS = {
    "full_assets/StandardShaderBall/standard_shader_ball_scene.usda": (
        # ground.ACEScg.exr (>= 4 MiB) is absent from the snapshot (PROVENANCE.md); the
        # ground draws its MaterialX look (mtlx context first) with the image's default
        ("</standard_shader_ball_scene/materials/ground>: texture '../maps/ground.ACEScg.exr' "
         "of </standard_shader_ball_scene/materials/ground/mtlximage1> not found; the image "
         "default used"),),
    "full_assets/Teapot/Teapot.usd": (),
    "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/vehicleVariants.usda": (
        DEGENERATE.format("tractor", 13), DEGENERATE.format("tractorShovel", 2)),
    "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda": (),
    "full_assets/SubdivisionSurfaces/Pyramid/Pyramid.usd": (),
    "test_assets/TextureFileFormatTests/all_files.usda": (),
    "test_assets/USDZ/CesiumMan/CesiumMan.usdz": (),
    "test_assets/USDZ/BoxAnimated/BoxAnimated.usdz": (),
    "test_assets/USDZ/AnimatedCube/AnimatedCube.usdz": (),
    "test_assets/USDZ/RiggedFigure/RiggedFigure.usdz": (),
    "test_assets/schemaTests/usdGeom/meshes/subdiv_catmullClark/subdiv_catmullClark.usda": (),
    "test_assets/foundation/stage_composition/payload/payload_same_folder.usda": (),
    "test_assets/foundation/stage_composition/class_inherit.usda": (),
    "test_assets/foundation/stage_composition/references/reference_same_folder.usda": (),
}


@pytest.mark.parametrize("asset", sorted(PINNED_WARNINGS))
def test_asset_renders_with_pinned_warnings(ctx, asset):
    path = shared_asset(WG + asset)
    frame, result = render_asset(path, 64, ctx=ctx)
    assert result.error is None, result.error
    assert MIN_COVERAGE <= result.coverage <= MAX_COVERAGE, result.coverage
    assert np.isfinite(frame.aovs["color"]).all()
    assert tuple(result.warnings) == PINNED_WARNINGS[asset]


def test_usdz_embedded_texture_decodes_through_ar():
    from pxr import Usd

    from delegate.settings import RenderSettings
    from delegate.usd.scene_delegate import UsdSceneDelegate
    stage = Usd.Stage.Open(str(shared_asset(WG + "test_assets/USDZ/CesiumMan/CesiumMan.usdz")))
    delegate = UsdSceneDelegate(stage, RenderSettings())
    snapshot, _ = delegate.sync(0.0)
    delegate.close()
    (material,) = snapshot.materials.values()
    tex = material.surface.texture("diffuseColor")
    assert tex.file.endswith(".usdz[0/CesiumMan_img0.jpg]")
    rgba = read_texture_image(tex.file, tex.color_space, max_size=64)
    assert rgba.shape[2] == 4 and 0.05 < rgba[..., :3].mean() < 0.95


def test_complexity_medium_refines_subdivision_meshes(ctx):
    path = shared_asset(WG + "test_assets/schemaTests/usdGeom/meshes/subdiv_catmullClark/"
                        "subdiv_catmullClark.usda")
    low, _ = render_asset(path, 64, ctx=ctx, complexity="low")
    medium, res = render_asset(path, 64, ctx=ctx, complexity="medium")
    assert res.error is None
    def cover(f):
        return float((f.aovs["color"][..., 3] > 0.5).mean())
    assert cover(medium) < cover(low)        # the refined surface shrinks inside its cage
