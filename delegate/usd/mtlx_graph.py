"""Evaluating MaterialX node networks into what the forward pass draws.

A surface input's upstream network reduces to a :class:`Const`, a :class:`Texture` or a
:class:`Primvar`; any other node raises :class:`UnsupportedNode` naming it, and the
material falls back (material.py). UsdShade prims (:class:`UsdNode`) and MaterialX
documents share one node interface: docs/design.md § delegate/usd/mtlx_graph.py.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pxr import UsdShade

from ..snapshot import RGB_CHANNELS, TextureData
from .mtlx_library import nodedef_defaults

# MaterialX address modes → TextureData wrap modes
ADDRESS_MODES = {"periodic": "repeat", "clamp": "clamp", "mirror": "mirror", "constant": "black"}
# MaterialX/OCIO colour-space names → TextureData.color_space (no gamut conversion: ACEScg
# textures are read as linear Rec.709, as the UsdPreviewSurface path does)
COLOR_SPACES = {"srgb_texture": "sRGB", "sRGB": "sRGB", "g22_rec709": "sRGB",
                "lin_rec709": "raw", "raw": "raw", "acescg": "raw", "lin_ap1": "raw",
                "ACEScg": "raw", "scene-linear Rec.709-sRGB": "raw"}
UV_SET = "st"          # what ND_texcoord_vector2 (index 0) reads, as UsdImaging maps it
PASS_THROUGH = ("ND_convert_", "ND_dot_", "ND_normalmap")


@dataclass(frozen=True)
class Const:
    value: tuple[float, ...]

    def rgb(self) -> tuple[float, float, float]:
        v = self.value
        return tuple(float(x) for x in (v * 3 if len(v) == 1 else v)[:3])

    def scalar(self) -> float:
        return float(np.mean(self.value[:3]))


@dataclass(frozen=True)
class Texture:
    data: TextureData


@dataclass(frozen=True)
class Primvar:
    name: str
    default: tuple[float, ...]


class UnsupportedNode(Exception):
    def __init__(self, path: str, node_id: str | None, why: str = "not supported"):
        super().__init__(f"<{path}> ({node_id or 'no info:id'}): {why}")
        self.path, self.node_id, self.why = path, node_id, why


def as_tuple(value) -> tuple[float, ...]:
    if isinstance(value, bool):
        return (float(value),)
    if isinstance(value, (int, float)):
        return (float(value),)
    return tuple(float(x) for x in np.asarray(value, np.float64).ravel())


class UsdNode:
    """A UsdShade shader prim at a time code, seen as a MaterialX node."""

    def __init__(self, shader: UsdShade.Shader, time, notes: list[str] | None = None):
        self.shader, self.time = shader, time
        self.notes = [] if notes is None else notes      # shared by the whole network
        self.node_id = shader.GetShaderId() or None
        self.path = str(shader.GetPath())

    def input(self, name: str):
        inp = self.shader.GetInput(name)
        attrs = inp.GetValueProducingAttributes(False) if inp else []
        if not attrs:
            return None, None
        if UsdShade.Output.IsOutput(attrs[0]):
            output = UsdShade.Output(attrs[0])
            return None, (UsdNode(UsdShade.Shader(attrs[0].GetPrim()), self.time, self.notes),
                          output.GetBaseName())
        return attrs[0].Get(self.time), None

    def file(self, name: str) -> tuple[str, str]:
        """(resolved path or "", authored path) of an asset input."""
        value, _ = self.input(name)
        if value is None or not hasattr(value, "path"):
            return "", ""
        return value.resolvedPath or "", value.path

    def color_space(self, name: str) -> str | None:
        inp = self.shader.GetInput(name)
        attrs = inp.GetValueProducingAttributes(False) if inp else []
        space = attrs[0].GetColorSpace() if attrs else ""
        return space or None


def evaluate(node, name: str):
    """Const, Texture or Primvar for ``node``'s input ``name`` (default if unauthored)."""
    value, upstream = node.input(name)
    if upstream is not None:
        return evaluate_output(*upstream)
    if value is None:
        value = nodedef_defaults(node.node_id or "").get(name)
    if value is None:
        return None
    return Const(as_tuple(value))


def evaluate_output(node, output: str):
    nid = node.node_id or ""
    if nid.startswith(("ND_image_", "ND_tiledimage_")):
        return _image(node, nid)
    if nid.startswith("ND_geompropvalue_"):
        prop, _ = node.input("geomprop")
        return Primvar(str(prop or ""), _default(node))
    if nid.startswith("ND_texcoord_"):
        return Primvar(UV_SET, (0.0, 0.0))
    if nid.startswith("ND_constant_"):
        return evaluate(node, "value")
    if nid.startswith(PASS_THROUGH):
        return _broadcast(evaluate(node, "in"), nid)
    if nid.startswith("ND_extract_"):
        return _extract(node, evaluate(node, "in"))
    if nid.startswith("ND_multiply_"):
        return _multiply(node, evaluate(node, "in1"), evaluate(node, "in2"))
    raise UnsupportedNode(node.path, node.node_id)


def _default(node) -> tuple[float, ...]:
    value = evaluate(node, "default")
    return value.value if isinstance(value, Const) else (0.0,)


def _broadcast(value, nid):
    if isinstance(value, Const) and len(value.value) == 1 and nid.endswith(("color3", "vector3")):
        return Const(value.value * 3)
    return value


def _extract(node, value):
    index = int(evaluate(node, "index").value[0])
    if isinstance(value, Const):
        return Const((value.value[index],))
    if isinstance(value, Texture) and value.data.channel == RGB_CHANNELS:
        return Texture(dataclasses.replace(value.data, channel=index))
    raise UnsupportedNode(node.path, node.node_id, "extract of a non-constant, non-RGB value")


def _multiply(node, a, b):
    if isinstance(a, Const) and isinstance(b, Const):
        n = max(len(a.value), len(b.value))
        va, vb = (np.resize(v.value, n) for v in (a, b))
        return Const(tuple(float(x) for x in va * vb))
    texture, factor = (a, b) if isinstance(a, Texture) else (b, a)
    if isinstance(texture, Texture) and isinstance(factor, Const):
        k = np.resize(factor.value, 4)
        k[3] = 1.0 if len(factor.value) < 4 else k[3]
        data = texture.data
        return Texture(dataclasses.replace(
            data, scale=tuple(float(x) for x in np.asarray(data.scale) * k),
            bias=tuple(float(x) for x in np.asarray(data.bias) * k)))
    raise UnsupportedNode(node.path, node.node_id, "product of two non-constant values")


def _image(node, nid: str):
    """A texture lookup; an image without a file authored is its ``default``, and so is
    one whose file does not resolve (MaterialX's rule), noted in ``node.notes``."""
    resolved, authored = node.file("file")
    fallback = _default(node)
    if not resolved:
        if authored:
            node.notes.append(f"texture {authored!r} of <{node.path}> not found")
        return Const(fallback)
    uv = evaluate(node, "texcoord")
    wrap = [ADDRESS_MODES.get(str(evaluate_str(node, k) or "periodic"), "repeat")
            for k in ("uaddressmode", "vaddressmode")]
    transform = (1.0, 1.0, 0.0, 0.0, 0.0)
    if nid.startswith("ND_tiledimage_"):
        tiling, offset = evaluate(node, "uvtiling").value, evaluate(node, "uvoffset").value
        transform = (tiling[0], tiling[1], 0.0, offset[0], offset[1])
    channel = 0 if nid.endswith("_float") else RGB_CHANNELS
    pad = list(fallback * 3 if len(fallback) == 1 else fallback)[:4]
    return Texture(TextureData(
        file=resolved, wrap_s=wrap[0], wrap_t=wrap[1], channel=channel,
        fallback=tuple(pad + [1.0] * (4 - len(pad))),
        color_space=COLOR_SPACES.get(node.color_space("file") or "", "auto"),
        uv_primvar=uv.name if isinstance(uv, Primvar) else UV_SET, uv_transform=transform))


def evaluate_str(node, name: str):
    value, _ = node.input(name)
    return value if value is not None else nodedef_defaults(node.node_id or "").get(name)
