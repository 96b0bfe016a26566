"""Float render targets: colour textures + a depth renderbuffer + their framebuffer,
(re)allocated when the size changes. Owned by a pass, freed by ``release()``."""

from __future__ import annotations

import moderngl

from .context import park_framebuffer


class RenderTarget:
    def __init__(self, ctx: moderngl.Context, components: tuple[int, ...]):
        self.ctx = ctx
        self.components = components           # channels of each colour attachment
        self.textures: list[moderngl.Texture] = []
        self.fbo: moderngl.Framebuffer | None = None
        self._depth = None
        self.size = (0, 0)

    def ensure(self, width: int, height: int) -> "RenderTarget":
        if self.size == (width, height):
            return self
        self.release()
        self.textures = [self.ctx.texture((width, height), c, dtype="f4") for c in self.components]
        for t in self.textures:
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._depth = self.ctx.depth_renderbuffer((width, height))
        self.fbo = self.ctx.framebuffer(self.textures, self._depth)
        self.size = (width, height)
        return self

    def begin(self, clear_color: tuple[float, float, float, float], clear_depth: float):
        """Bind, set the full viewport and clear."""
        self.fbo.use()
        self.fbo.viewport = (0, 0, *self.size)
        self.fbo.clear(*clear_color, depth=clear_depth)

    def release(self):
        park_framebuffer(self.ctx)
        for obj in (self.fbo, self._depth, *self.textures):
            if obj is not None:
                obj.release()
        self.fbo, self._depth, self.textures = None, None, []
        self.size = (0, 0)
