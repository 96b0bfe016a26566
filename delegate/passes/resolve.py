"""Resolve pass: the forward pass's S×S-supersampled attachments → one pixel per
requested AOV, on the GPU (``glsl/resolve.frag``; rules and numpy twin in
``delegate/render/aovs.py``), into resolved targets the size of the image (or tile),
written top row first so a readback needs no flip.

Resolved targets are half floats for colour-like AOVs of a half output, float otherwise;
only the requested AOVs get one. Owned by the Renderer, freed by ``release()``.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..frame import AOVS, glsl_defines, resolved_components, resolved_dtype
from ..gl.bindings import Unit, resolve_unit
from ..gl.readback import Plane
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..io.texture_image import TextureReadError
from .textures import upload_image


class ResolvePass:
    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (), depth=False)
        self._vaos: dict[int, moderngl.VertexArray] = {}   # per program: no vertex buffers
        self._dome = ("", None)                  # (path, texture) of the dome's image

    def run(self, forward_target: RenderTarget, attachments: tuple[str, ...], aovs,
            width: int, height: int, half: bool, dome=None, clip_from_world=None
            ) -> tuple[RenderTarget, tuple[Plane, ...]]:
        """Resolve into a width × height target; returns it and the planes to read back.
        ``dome`` (LightData) with the (tile) view's ``clip_from_world``: the colour's
        uncovered share shows the dome (``include/dome.glsl``)."""
        aovs = tuple(aovs)
        self._target.set_layout(tuple(resolved_components(a) for a in aovs),
                                tuple(resolved_dtype(a, half) for a in aovs))
        self._target.ensure(width, height)
        defines = {**glsl_defines(), **{f"HAS_{a.upper()}": 1 for a in attachments},
                   **{f"LOC_{a.upper()}": i for i, a in enumerate(aovs)}}
        if half:
            defines["HALF_OUTPUT"] = 1
        background = dome is not None and "color" in aovs and "color" in attachments
        if background:
            defines["DOME_BACKGROUND"] = 1
        prog = self.param.programs.program("fullscreen.vert", "resolve.frag", defines)
        if background:
            self._dome_uniforms(prog, dome, clip_from_world, width, height)
        ctx = self.param.ctx
        with self.param.timed_pass("resolve"):
            self._target.fbo.use()
            self._target.fbo.viewport = (0, 0, width, height)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
            for name, tex in zip(attachments, forward_target.textures):
                tex.use(resolve_unit(name))
            set_uniforms(prog, {"u_samples": self.param.settings.pixel_samples, "u_rows": height})
            vao = self._vaos.get(prog.glo)
            if vao is None:
                vao = self._vaos[prog.glo] = ctx.vertex_array(prog, [])
            vao.render(moderngl.TRIANGLES, vertices=3)
        planes = tuple(Plane(a, i, AOVS[a].channels, resolved_dtype(a, half))
                       for i, a in enumerate(aovs))
        return self._target, planes

    def _dome_uniforms(self, prog, dome, clip_from_world, width: int, height: int):
        texture = self._dome_texture(dome.texture_file) if dome.texture_file else None
        if texture is not None:
            texture.use(Unit.DOME_TEXTURE)
        scale = dome.texture_scale if texture is not None else dome.radiance
        set_uniforms(prog, {
            "u_world_from_clip": mat4_bytes(np.linalg.inv(clip_from_world)),
            "u_dome_from_world": np.ascontiguousarray(
                dome.world_from_light[:3, :3], np.float32).tobytes(),  # Rᵀ, column-major
            "u_dome_radiance": tuple(float(x) for x in scale),
            "u_dome_textured": texture is not None,
            "u_view_size": (float(width), float(height))})

    def _dome_texture(self, path: str):
        """The dome's lat-long image on the GPU (read once per path; None if unreadable:
        the light's reader has already warned)."""
        if self._dome[0] != path:
            if self._dome[1] is not None:
                self._dome[1].release()
            try:     # read at level 0 only (textureLod): no mips to build
                tex = upload_image(self.param, path, "auto", mipmaps=False)
            except (ImportError, OSError, TextureReadError):
                self._dome = (path, None)
                return None
            tex.repeat_x, tex.repeat_y = True, False
            self._dome = (path, tex)
        return self._dome[1]

    def release(self):
        if self._dome[1] is not None:
            self._dome[1].release()
        self._dome = ("", None)
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        self._target.release()
