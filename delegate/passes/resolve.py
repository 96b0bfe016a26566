"""Resolve pass: the forward pass's S×S-supersampled attachments → one pixel per
requested AOV, on the GPU (``glsl/resolve.frag``; rules and numpy twin in
``delegate/render/aovs.py``), into resolved targets the size of the image (or tile),
written top row first so a readback needs no flip.

Resolved targets are half floats for colour-like AOVs of a half output, float otherwise;
only the requested AOVs get one. Owned by the Renderer, freed by ``release()``.
"""

from __future__ import annotations

import moderngl

from ..gl.readback import Plane
from ..gl.targets import RenderTarget
from ..render.aovs import AOVS, glsl_defines, resolved_components, resolved_dtype

# Texture units of the forward attachments while resolving (after the frame's passes).
FIRST_INPUT_UNIT = 0


class ResolvePass:
    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (), depth=False)
        self._vaos: dict[int, moderngl.VertexArray] = {}   # per program: no vertex buffers

    def run(self, forward_target: RenderTarget, attachments: tuple[str, ...], aovs,
            width: int, height: int, half: bool) -> tuple[RenderTarget, tuple[Plane, ...]]:
        """Resolve into a width × height target; returns it and the planes to read back."""
        aovs = tuple(aovs)
        self._target.set_layout(tuple(resolved_components(a) for a in aovs),
                                tuple(resolved_dtype(a, half) for a in aovs))
        self._target.ensure(width, height)
        defines = {**glsl_defines(), **{f"HAS_{a.upper()}": 1 for a in attachments},
                   **{f"LOC_{a.upper()}": i for i, a in enumerate(aovs)}}
        if half:
            defines["HALF_OUTPUT"] = 1
        prog = self.param.programs.program("fullscreen.vert", "resolve.frag", defines)
        ctx = self.param.ctx
        with self.param.timed_pass("resolve"):
            self._target.fbo.use()
            self._target.fbo.viewport = (0, 0, width, height)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
            for unit, (name, tex) in enumerate(zip(attachments, forward_target.textures)):
                tex.use(FIRST_INPUT_UNIT + unit)
                uniform = f"u_{name}"
                if uniform in prog:
                    prog[uniform] = FIRST_INPUT_UNIT + unit
            prog["u_samples"] = self.param.settings.pixel_samples
            prog["u_rows"] = height
            vao = self._vaos.get(prog.glo)
            if vao is None:
                vao = self._vaos[prog.glo] = ctx.vertex_array(prog, [])
            vao.render(moderngl.TRIANGLES, vertices=3)
        planes = tuple(Plane(a, i, AOVS[a].channels, resolved_dtype(a, half))
                       for i, a in enumerate(aovs))
        return self._target, planes

    def release(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        self._target.release()
