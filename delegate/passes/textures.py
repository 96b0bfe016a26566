"""GPU textures for UsdPreviewSurface networks: decode once per (file, colour space),
bind per draw (hdEmbree-style lifecycle: the ForwardPass owns the cache and calls
``release``).

Slots (forward.frag ``u_tex[k]``): the inputs in ``TEXTURE_SLOTS``, bound to texture units
``FIRST_TEXTURE_UNIT + k`` (unit 0 is the shadow atlas). Textures use GL_REPEAT wrap;
clamp/mirror/black are applied in the shader on top of a clamp-to-edge sampler, and
the shader samples with ``textureGrad`` of the unwrapped uv so wrapped seams keep
their mip level. An unreadable file warns once per path and the draw uses the
material's constant (the texture's authored fallback).
"""

from __future__ import annotations

import logging

import moderngl
import numpy as np

from ..gl.bindings import Unit
from ..io.texture_image import TextureReadError, read_texture_image
from ..snapshot import TextureData

log = logging.getLogger(__name__)

TEXTURE_SLOTS = ("diffuseColor", "emissiveColor", "roughness", "metallic", "opacity", "normal")
MAX_TEXTURE_SIZE = 1024        # texels per side; larger images are box-downsampled
WRAP_IDS = {"repeat": 0, "clamp": 1, "mirror": 2, "black": 3}


def uv_matrix(uv_transform) -> np.ndarray:
    """UsdTransform2d (sx, sy, rotation°, tx, ty) → 3×3: translate · rotate · scale."""
    sx, sy, deg, tx, ty = uv_transform
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c * sx, -s * sy, tx], [s * sx, c * sy, ty], [0.0, 0.0, 1.0]])


def upload_image(param, path: str, color_space: str, mipmaps: bool = True) -> moderngl.Texture:
    """An image file decoded (``read_texture_image``: linear RGBA, at most MAX_TEXTURE_SIZE
    per side) into an RGBA16F texture with linear filtering (and box mips); counted in the
    frame's upload stats. Raises TextureReadError or OSError."""
    rgba = read_texture_image(path, color_space, MAX_TEXTURE_SIZE)
    h, w = rgba.shape[:2]
    gl_tex = param.ctx.texture((w, h), 4, rgba.astype(np.float16).tobytes(), dtype="f2")
    param.stats.uploads += 1
    param.stats.uploaded_bytes += rgba.size * 2
    if mipmaps:
        gl_tex.build_mipmaps()
        gl_tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    else:
        gl_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    return gl_tex


class TextureCache:
    """Decoded textures by (file, colour space) and samplers by wrap modes."""

    def __init__(self, param):
        self.param = param
        self._textures: dict[tuple[str, str], moderngl.Texture | None] = {}
        self._samplers: dict[tuple[bool, bool], moderngl.Sampler] = {}

    def texture(self, tex: TextureData) -> moderngl.Texture | None:
        key = (tex.file, tex.color_space)
        if key not in self._textures:
            self._textures[key] = self._load(tex)
        return self._textures[key]

    def _load(self, tex: TextureData) -> moderngl.Texture | None:
        try:
            return upload_image(self.param, tex.file, tex.color_space)
        except (TextureReadError, OSError) as e:
            log.warning("texture %s; fallback used", e)
            return None

    def sampler(self, tex: TextureData) -> moderngl.Sampler:
        key = (tex.wrap_s == "repeat", tex.wrap_t == "repeat")
        if key not in self._samplers:
            self._samplers[key] = self.param.ctx.sampler(
                repeat_x=key[0], repeat_y=key[1],
                filter=(moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR))
        return self._samplers[key]

    def bind(self, surface) -> dict:
        """Bind the surface's textures to their units; returns the slot uniforms."""
        on, scale, bias, channel, wrap, uv_rows = [], [], [], [], [], []
        for k, name in enumerate(TEXTURE_SLOTS):
            tex = surface.texture(name) if surface is not None else None
            gl_tex = self.texture(tex) if tex is not None else None
            on.append(gl_tex is not None)
            tex = tex or TextureData("")
            if gl_tex is not None:
                gl_tex.use(Unit.MATERIAL_FIRST + k)
                self.sampler(tex).use(Unit.MATERIAL_FIRST + k)
            scale.append(tex.scale)
            bias.append(tex.bias)
            channel.append(tex.channel)
            wrap.append((WRAP_IDS[tex.wrap_s], WRAP_IDS[tex.wrap_t]))
            m = uv_matrix(tex.uv_transform)
            uv_rows += [tuple(m[0]), tuple(m[1])]
        return {"u_tex_on": on, "u_tex_scale": scale, "u_tex_bias": bias,
                "u_tex_channel": channel, "u_tex_wrap": wrap, "u_tex_uv_rows": uv_rows}

    def unbind(self):
        for k in range(len(TEXTURE_SLOTS)):
            moderngl_unbind_sampler(self.param.ctx, Unit.MATERIAL_FIRST + k)

    def release(self):
        for t in self._textures.values():
            if t is not None:
                t.release()
        for s in self._samplers.values():
            s.release()
        self._textures.clear()
        self._samplers.clear()


def moderngl_unbind_sampler(ctx, unit: int):
    """Leave no sampler object on a unit other passes use with texture parameters."""
    ctx.clear_samplers(unit, unit + 1)


def fit_arrays(program, uniforms: dict) -> dict:
    """Trim array uniforms to the length the driver kept (trailing unused elements of a
    uniform array may be optimised away)."""
    out = {}
    for name, value in uniforms.items():
        member = program.get(name, None) if isinstance(value, list) else None
        if member is not None:
            value = value[:max(member.array_length, 1)]
        out[name] = value
    return out
