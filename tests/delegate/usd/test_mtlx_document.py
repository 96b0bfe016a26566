"""Materials defined in .mtlx documents referenced from USD (usd-core cannot compose
them): the binding's missing target is read from the document (mtlx_document.py)."""

import numpy as np
import pytest
from pxr import Usd

from delegate.usd.mtlx_document import find_mtlx_material
from tests.conftest import shared_asset

from .usd_helpers import snapshot

MTLX = """<?xml version="1.0"?>
<materialx version="1.39">
  <standard_surface name="wax_surface" type="surfaceshader">
    <input name="base_color" type="color3" value="0.1, 0.2, 0.3" />
    <input name="specular_roughness" type="float" value="0.4" />
    <input name="subsurface" type="float" value="1" />
    <input name="subsurface_color" type="color3" value="0.9, 0.8, 0.7" />
    <input name="subsurface_radius" type="color3" value="1, 1, 1" />
    <input name="subsurface_scale" type="float" value="0.1" />
  </standard_surface>
  <surfacematerial name="wax" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="wax_surface" />
  </surfacematerial>
</materialx>
"""

USDA = """#usda 1.0
(
    metersPerUnit = 0.01
)
def Scope "Looks" (
    prepend references = @looks.mtlx@</MaterialX/Materials>
)
{
}
def Mesh "quad" (
    prepend apiSchemas = ["MaterialBindingAPI"]
)
{
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    rel material:binding = </Looks/wax>
}
"""


def test_material_from_a_referenced_mtlx_document(tmp_path):
    (tmp_path / "looks.mtlx").write_text(MTLX)
    (tmp_path / "scene.usda").write_text(USDA)
    stage = Usd.Stage.Open(str(tmp_path / "scene.usda"))
    assert not stage.GetPrimAtPath("/Looks/wax")               # usd-core: no mtlx plugin
    ref = find_mtlx_material(stage, "/Looks/wax")
    assert ref.material == "wax" and ref.file.endswith("looks.mtlx")
    assert find_mtlx_material(stage, "/Looks/nope") is None
    snap = snapshot(stage, strict=True)
    assert snap.meshes[0].material_path == "/Looks/wax"
    m = snap.materials["/Looks/wax"]
    assert m.surface.diffuse_color == pytest.approx((0.9, 0.8, 0.7)) and m.surface.roughness == \
        pytest.approx(0.4)
    sigma_t = np.array(m.translucent.sigma_s) + np.array(m.translucent.sigma_a)
    assert sigma_t == pytest.approx(1.0 / (0.1 * 10.0) * np.ones(3))   # 1 mm mean free path


SHADER_BALL = "usd-wg-assets/full_assets/StandardShaderBall/standard_shader_ball_scene.usda"


@pytest.mark.parametrize("model", ["standard_surface", "OpenPBRSurface"])
def test_shader_ball_materialx_variants(model):
    """The usd-wg shader ball's example_material variants bind materials of .mtlx files:
    each reads its look (numbers from the files), bubblegum its subsurface medium."""
    stage = Usd.Stage.Open(str(shared_asset(SHADER_BALL)))
    root = stage.GetPrimAtPath("/standard_shader_ball_scene")
    examples = stage.GetPrimAtPath("/standard_shader_ball_scene/materials/examples")
    examples.GetVariantSets().GetVariantSet("material_model").SetVariantSelection(model)
    looks = {}
    for name in ("gold", "plastic", "glass", "bubblegum"):
        root.GetVariantSets().GetVariantSet("example_material").SetVariantSelection(f"mtlx_{name}")
        snap = snapshot(stage)
        looks[name] = snap.materials[f"/standard_shader_ball_scene/materials/examples/mtlx/{name}"]
    assert looks["gold"].surface.metallic == 1.0
    assert looks["gold"].surface.diffuse_color == pytest.approx((0.910751, 0.793992, 0.405919))
    assert looks["plastic"].surface.roughness == pytest.approx(0.15)
    assert looks["glass"].surface.opacity == pytest.approx(0.25)
    bubblegum = looks["bubblegum"]
    assert bubblegum.surface.diffuse_color == pytest.approx((1.0, 0.22, 0.493))
    # radius (1, 0, 0.068) × 0.0325 cm: red mean free path 0.325 mm
    sigma_t = np.array(bubblegum.translucent.sigma_s) + np.array(bubblegum.translucent.sigma_a)
    assert sigma_t[0] == pytest.approx(1 / 0.325) and bubblegum.translucent.ior == \
        pytest.approx(1.584)
