"""Render targets: colour textures (+ an optional depth renderbuffer) and their
framebuffer, (re)allocated when the size or the attachment layout changes. Owned by a
pass, freed by ``release()``."""

from __future__ import annotations

import moderngl

from .context import park_framebuffer

# Bytes per texel of the depth renderbuffer (DEPTH_COMPONENT24 is stored in 32 bits).
DEPTH_BYTES = 4
DTYPE_BYTES = {"f1": 1, "f2": 2, "f4": 4}


class RenderTarget:
    def __init__(self, ctx: moderngl.Context, components: tuple[int, ...],
                 dtypes: tuple[str, ...] | None = None, depth: bool = True):
        self.ctx = ctx
        self.components = components           # channels of each colour attachment
        self.dtypes = dtypes or ("f4",) * len(components)
        self.depth = depth
        self.textures: list[moderngl.Texture] = []
        self.fbo: moderngl.Framebuffer | None = None
        self._depth = None
        self.size = (0, 0)
        self._allocated = None

    def set_layout(self, components: tuple[int, ...], dtypes: tuple[str, ...] | None = None):
        """Change the attachments; the next ``ensure`` reallocates if they differ."""
        self.components = tuple(components)
        self.dtypes = tuple(dtypes or ("f4",) * len(components))

    def ensure(self, width: int, height: int) -> RenderTarget:
        layout = (width, height, self.components, self.dtypes, self.depth)
        if self._allocated == layout:
            return self
        self.release()
        self.textures = [self.ctx.texture((width, height), c, dtype=d)
                         for c, d in zip(self.components, self.dtypes)]
        for t in self.textures:
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        if self.depth:
            self._depth = self.ctx.depth_renderbuffer((width, height))
        self.fbo = self.ctx.framebuffer(self.textures, self._depth)
        self.size = (width, height)
        self._allocated = layout
        return self

    @property
    def depth_buffer(self):
        """The depth renderbuffer (None without one); another framebuffer may share it."""
        return self._depth

    def begin(self, clear_color: tuple[float, float, float, float], clear_depth: float):
        """Bind, set the full viewport and clear."""
        self.fbo.use()
        self.fbo.viewport = (0, 0, *self.size)
        self.fbo.clear(*clear_color, depth=clear_depth)

    def bytes_per_texel(self) -> int:
        return sum(c * DTYPE_BYTES[d] for c, d in zip(self.components, self.dtypes)) + \
            (DEPTH_BYTES if self.depth else 0)

    def release(self):
        park_framebuffer(self.ctx)
        for obj in (self.fbo, self._depth, *self.textures):
            if obj is not None:
                obj.release()
        self.fbo, self._depth, self.textures = None, None, []
        self.size = (0, 0)
        self._allocated = None
