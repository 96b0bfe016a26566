"""Peeled-thickness pass (setting ``peeled_thickness``): a second R32F atlas with the
shadow atlas's tiles, where each texel holds the length of the light ray inside matter
with the air gaps left out (Σ exit metrics − Σ entry metrics, additive blending; shaders
``thickness_peel.vert/frag``). The forward pass takes d = min(nearest-entry thickness,
this): exact for a convex object, and for a point that is the last exit along its ray
(a torus back-lit through its hole) or the exit of the first segment.

Float32 note: the sum cancels metrics of the size of the scene's distance from the light
origin plane, so the error is ~ε32·|metric|·crossings (1e-6 of a 100-unit scene)."""

from __future__ import annotations

import moderngl

from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms, tile_clipping
from ..lighting.layout import LightLayout


class ThicknessPeelPass:
    """Owns the peeled-thickness atlas; the Renderer calls ``run`` after the shadow pass
    and binds ``atlas`` to ``Unit.THICKNESS_ATLAS`` for the forward pass; ``release`` frees it."""

    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (1,))

    @property
    def atlas(self) -> moderngl.Texture | None:
        return self._target.textures[0] if self._target.textures else None

    def run(self, layout: LightLayout, casters):
        self._target.ensure(*layout.atlas_size)
        ctx = self.param.ctx
        prog = self.param.programs.program("thickness_peel.vert", "thickness_peel.frag")
        set_uniforms(prog, layout.tile_uniforms())
        with self.param.timed_pass("thickness_peel"), tile_clipping(ctx):
            self._target.begin((0.0, 0.0, 0.0, 0.0), 1.0)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE
            ctx.blend_equation = moderngl.FUNC_ADD
            try:
                for mesh in casters:
                    mesh.draw(prog, instances=len(layout.tiles))
            finally:
                ctx.disable(moderngl.BLEND)
                ctx.blend_func = moderngl.DEFAULT_BLENDING

    def release(self):
        self._target.release()
