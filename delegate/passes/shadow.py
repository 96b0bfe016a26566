"""Shadow pass: every shadow tile of every light in one R32F atlas, one instanced draw
per caster mesh (instances = tiles × mesh instances). Texels store the light's distance
metric (lights.glsl); cleared texels hold SHADOW_FAR_METRIC."""

from __future__ import annotations

import moderngl

from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms, tile_clipping
from ..render.light_layout import LightLayout

SHADOW_FAR_METRIC = 1.0e30  # must equal lights.glsl


class ShadowPass:
    """Owns the shadow atlas; the Renderer calls ``run`` and binds ``atlas`` for later passes."""

    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (1,))
        self._dummy = None

    @property
    def atlas(self) -> moderngl.Texture | None:
        return self._target.textures[0] if self._target.textures else None

    def dummy_atlas(self) -> moderngl.Texture:
        """A 1×1 far-metric atlas bound when nothing is shadowed."""
        if self._dummy is None:
            import numpy as np
            self._dummy = self.param.ctx.texture((1, 1), 1, np.array([SHADOW_FAR_METRIC], "f4").tobytes(),
                                                 dtype="f4")
        return self._dummy

    def run(self, layout: LightLayout, casters, tiles: list[int] | None = None):
        """Draw ``tiles`` (atlas tile indices; None = all, clearing the whole atlas)."""
        cols, rows = layout.grid
        s = layout.tile_size
        self._target.ensure(cols * s, rows * s)
        ctx = self.param.ctx
        prog = self.param.programs.program("shadow.vert", "shadow.frag")
        u = layout.tile_uniforms()
        if tiles is not None:
            u.update(u_tile_count=len(tiles),
                     u_draw_tiles=list(tiles) + [0] * (len(u["u_draw_tiles"]) - len(tiles)))
        set_uniforms(prog, u)
        with self.param.timed_pass("shadow"), tile_clipping(ctx):
            if tiles is None:
                self._target.begin((SHADOW_FAR_METRIC, 0.0, 0.0, 0.0), 1.0)
            else:
                self._target.fbo.use()
                self._target.fbo.viewport = (0, 0, *self._target.size)
                for t in tiles:   # scissored clears: the other tiles keep their maps
                    self._target.fbo.clear(SHADOW_FAR_METRIC, 0.0, 0.0, 0.0, depth=1.0,
                                           viewport=layout.tile_rect(t))
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.depth_func = "<"
            count = len(layout.tiles) if tiles is None else len(tiles)
            for mesh in casters:
                mesh.draw(prog, instances=count)

    def release(self):
        self._target.release()
        if self._dummy is not None:
            self._dummy.release()
            self._dummy = None
