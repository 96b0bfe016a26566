"""Shadow pass: every shadow tile of every light in one R32F atlas, one instanced draw
per caster mesh (instances = tiles × mesh instances). Texels store the light's distance
metric (lights.glsl); cleared texels hold SHADOW_FAR_METRIC."""

from __future__ import annotations

import moderngl

from ..gl.context import park_framebuffer
from ..gl.uniforms import set_uniforms, tile_clipping
from ..render.light_layout import LightLayout

SHADOW_FAR_METRIC = 1.0e30  # must equal lights.glsl


class ShadowPass:
    """Owns the shadow atlas; the Renderer calls ``run`` and binds ``atlas`` for later passes."""

    def __init__(self, param):
        self.param = param
        self.atlas: moderngl.Texture | None = None
        self._depth = None
        self._fbo = None
        self._size = (0, 0)
        self._dummy = None

    def _ensure(self, width: int, height: int):
        if self._size == (width, height):
            return
        self.release()
        ctx = self.param.ctx
        self.atlas = ctx.texture((width, height), 1, dtype="f4")
        self.atlas.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._depth = ctx.depth_renderbuffer((width, height))
        self._fbo = ctx.framebuffer([self.atlas], self._depth)
        self._size = (width, height)

    def dummy_atlas(self) -> moderngl.Texture:
        """A 1×1 far-metric atlas bound when nothing is shadowed."""
        if self._dummy is None:
            import numpy as np
            self._dummy = self.param.ctx.texture((1, 1), 1, np.array([SHADOW_FAR_METRIC], "f4").tobytes(),
                                                 dtype="f4")
        return self._dummy

    def run(self, layout: LightLayout, casters):
        cols, rows = layout.grid
        s = layout.tile_size
        self._ensure(cols * s, rows * s)
        ctx = self.param.ctx
        prog = self.param.programs.program("shadow.vert", "shadow.frag")
        uniforms = layout.uniforms()
        uniforms["u_tile_count"] = len(layout.tiles)
        uniforms["u_tile_light"] = [light for light, _ in layout.tiles] + \
            [0] * (len(uniforms["u_light_type"]) * 6 - len(layout.tiles))
        set_uniforms(prog, uniforms)
        with self.param.timed_pass("shadow"), tile_clipping(ctx):
            self._fbo.use()
            self._fbo.viewport = (0, 0, cols * s, rows * s)
            self._fbo.clear(SHADOW_FAR_METRIC, 0.0, 0.0, 0.0, depth=1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.depth_func = "<"
            for mesh in casters:
                mesh.draw(prog, instances=len(layout.tiles))

    def release(self):
        park_framebuffer(self.param.ctx)
        for obj in (self._fbo, self._depth, self.atlas):
            if obj is not None:
                obj.release()
        self._fbo = self._depth = self.atlas = None
        self._size = (0, 0)
        if self._dummy is not None:
            self._dummy.release()
            self._dummy = None
