"""MaterialX node networks → Const / Texture / Primvar (delegate/usd/mtlx_graph.py):
images and their parameters, tiled images, extract/convert/multiply/constant nodes,
geompropvalue and texcoord, missing textures, unsupported nodes."""

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Sdf, Usd, UsdShade

from delegate.snapshot import RGB_CHANNELS
from delegate.usd.mtlx_graph import (
    Const,
    Primvar,
    Texture,
    UnsupportedNode,
    UsdNode,
    evaluate,
)

from .usd_helpers import mtlx_node

C3, F, V2, V3 = (Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float,
                 Sdf.ValueTypeNames.Float2, Sdf.ValueTypeNames.Vector3f)
S, A, INT = Sdf.ValueTypeNames.String, Sdf.ValueTypeNames.Asset, Sdf.ValueTypeNames.Int


@pytest.fixture
def png(tmp_path):
    path = tmp_path / "red.png"
    buf = oiio.ImageBuf(oiio.ImageSpec(4, 4, 3, "uint8"))
    oiio.ImageBufAlgo.fill(buf, (1.0, 0.0, 0.0))
    assert buf.write(str(path))
    return path


def surface_input(stage, name, type_name, upstream):
    """evaluate() of a standard_surface input connected to ``upstream``."""
    out = mtlx_node(stage, "/M/surface", "ND_standard_surface_surfaceshader",
                    **{name: (type_name, upstream)})
    node = UsdNode(UsdShade.Shader(out.GetPrim()), Usd.TimeCode.Default())
    return evaluate(node, name), node


def test_image_becomes_a_texture_with_its_parameters(stage, png):
    uv = mtlx_node(stage, "/M/uv", "ND_geompropvalue_vector2", V2, geomprop=(S, "uv1"))
    image = mtlx_node(stage, "/M/img", "ND_image_color3", C3, file=(A, str(png)),
                      default=(C3, (0.1, 0.2, 0.3)), uaddressmode=(S, "clamp"),
                      vaddressmode=(S, "mirror"), texcoord=(V2, uv))
    image.GetPrim().GetAttribute("inputs:file").SetColorSpace("srgb_texture")
    value, _ = surface_input(stage, "base_color", C3, image)
    assert isinstance(value, Texture)
    t = value.data
    assert t.file == str(png) and (t.wrap_s, t.wrap_t) == ("clamp", "mirror")
    assert t.fallback == pytest.approx((0.1, 0.2, 0.3, 1.0)) and t.channel == RGB_CHANNELS
    assert t.color_space == "sRGB" and t.uv_primvar == "uv1"


def test_tiled_image_extract_and_multiply(stage, png):
    tiled = mtlx_node(stage, "/M/tiled", "ND_tiledimage_color3", C3, file=(A, str(png)),
                      uvtiling=(V2, (4.0, 2.0)), uvoffset=(V2, (0.5, 0.25)))
    red = mtlx_node(stage, "/M/red", "ND_extract_color3", F, index=(INT, 0), **{"in": (C3, tiled)})
    half = mtlx_node(stage, "/M/half", "ND_multiply_float", F, in1=(F, red), in2=(F, 0.5))
    value, _ = surface_input(stage, "specular_roughness", F, half)
    t = value.data
    assert t.channel == 0 and t.uv_transform == pytest.approx((4.0, 2.0, 0.0, 0.5, 0.25))
    assert t.scale == pytest.approx((0.5, 0.5, 0.5, 1.0)) and t.bias == pytest.approx((0,) * 4)
    assert t.uv_primvar == "st" and t.wrap_s == "repeat"          # nodedef defaults


def test_constant_convert_and_products_of_constants(stage):
    k = mtlx_node(stage, "/M/k", "ND_constant_float", F, value=(F, 0.5))
    c = mtlx_node(stage, "/M/c", "ND_convert_float_color3", C3, **{"in": (F, k)})
    m = mtlx_node(stage, "/M/m", "ND_multiply_color3", C3, in1=(C3, c), in2=(C3, (1, 2, 4)))
    value, _ = surface_input(stage, "base_color", C3, m)
    assert value == Const((0.5, 1.0, 2.0))


def test_geompropvalue_and_texcoord_are_primvars(stage):
    cd = mtlx_node(stage, "/M/cd", "ND_geompropvalue_color3", C3, geomprop=(S, "displayColor"),
                   default=(C3, (1, 1, 1)))
    value, _ = surface_input(stage, "base_color", C3, cd)
    assert value == Primvar("displayColor", (1.0, 1.0, 1.0))
    st = mtlx_node(stage, "/M2/st", "ND_texcoord_vector2", V2)
    out = mtlx_node(stage, "/M2/s", "ND_standard_surface_surfaceshader", base_color=(C3, st))
    node = UsdNode(UsdShade.Shader(out.GetPrim()), Usd.TimeCode.Default())
    assert evaluate(node, "base_color") == Primvar("st", (0.0, 0.0))


def test_image_without_file_is_its_default_missing_file_noted(stage):
    empty = mtlx_node(stage, "/M/empty", "ND_image_vector3", V3, default=(V3, (0.0, 0.5, 1.0)))
    value, node = surface_input(stage, "emission_color", C3, empty)
    assert value == Const((0.0, 0.5, 1.0)) and node.notes == []
    missing = mtlx_node(stage, "/N/gone", "ND_image_color3", C3, file=(A, "gone.exr"),
                        default=(C3, (0.25, 0.25, 0.25)))
    value, node = surface_input(stage, "base_color", C3, missing)
    assert value == Const((0.25, 0.25, 0.25))
    assert len(node.notes) == 1 and "'gone.exr'" in node.notes[0] and "</N/gone>" in node.notes[0]


def test_unsupported_node_names_itself(stage):
    noise = mtlx_node(stage, "/M/noise", "ND_fractal3d_color3", C3)
    out = mtlx_node(stage, "/M/s", "ND_standard_surface_surfaceshader", base_color=(C3, noise))
    node = UsdNode(UsdShade.Shader(out.GetPrim()), Usd.TimeCode.Default())
    with pytest.raises(UnsupportedNode) as e:
        evaluate(node, "base_color")
    assert e.value.path == "/M/noise" and e.value.node_id == "ND_fractal3d_color3"


def test_texture_times_texture_is_unsupported(stage, png):
    a = mtlx_node(stage, "/M/a", "ND_image_color3", C3, file=(A, str(png)))
    m = mtlx_node(stage, "/M/m", "ND_multiply_color3", C3, in1=(C3, a), in2=(C3, a))
    with pytest.raises(UnsupportedNode, match="product of two non-constant"):
        surface_input(stage, "base_color", C3, m)


def test_values_through_a_node_graph_interface(stage):
    """Connections through a NodeGraph's outputs and a material interface input."""
    material = UsdShade.Material.Define(stage, "/Looks/m")
    graph = UsdShade.NodeGraph.Define(stage, "/Looks/m/graph")
    knob = material.CreateInput("tint", C3)
    knob.Set((0.3, 0.6, 0.9))
    const = mtlx_node(stage, "/Looks/m/graph/k", "ND_constant_color3", C3, value=(C3, (0, 0, 0)))
    UsdShade.Shader(const.GetPrim()).GetInput("value").ConnectToSource(knob)
    graph_out = graph.CreateOutput("out", C3)
    graph_out.ConnectToSource(const)
    value, _ = surface_input(stage, "base_color", C3, graph_out)
    assert value == Const(tuple(np.float32([0.3, 0.6, 0.9]).astype(float)))
