"""Box-filter mip chains of float textures, built by a compute shader.

``glGenerateMipmap`` gives the same box mean on power-of-two textures, but its first use
in a process costs llvmpipe ~80 ms of shader JIT per texture format that Mesa's on-disk
shader cache does not keep — the largest single item of a translucent frame's start-up.
Our own program (``glsl/box_mip.comp``) is kept by that cache (~1.5 ms on later runs).

moderngl (5.13) can neither allocate a texture's mip levels without generating them nor
write a level that is not allocated, so the levels are allocated once per texture with
``glTexImage2D`` through the EGL context's own entry points (``eglGetProcAddress``).
"""

from __future__ import annotations

import ctypes
import ctypes.util

import moderngl
import numpy as np

from ..errors import GLContextError
from .bindings import BOX_MIP_GROUP, Image
from .context import LIBRARY_SONAMES

SHADER = "box_mip.comp"
GL_TEXTURE_2D = 0x0DE1
GL_TEXTURE0 = 0x84C0
GL_RGBA = 0x1908
GL_FLOAT = 0x1406
GL_RGBA32F = 0x8814
GL_SHADER_IMAGE_ACCESS_BARRIER_BIT = 0x20
GL_TEXTURE_FETCH_BARRIER_BIT = 0x08

_entry_points = None


def _gl():
    """glActiveTexture, glBindTexture, glTexImage2D of the current EGL context."""
    global _entry_points
    if _entry_points is None:
        name = LIBRARY_SONAMES["libegl"]
        try:
            egl = ctypes.CDLL(name)
        except OSError:
            found = ctypes.util.find_library("EGL")
            if not found:
                raise GLContextError(f"cannot load {name} to allocate mip levels") from None
            egl = ctypes.CDLL(found)
        lookup = egl.eglGetProcAddress
        lookup.restype, lookup.argtypes = ctypes.c_void_p, [ctypes.c_char_p]

        def entry(fn: str, *argtypes):
            address = lookup(fn.encode())
            if not address:
                raise GLContextError(f"eglGetProcAddress({fn}) found no entry point")
            return ctypes.CFUNCTYPE(None, *argtypes)(address)
        u, i = ctypes.c_uint, ctypes.c_int
        _entry_points = (entry("glActiveTexture", u), entry("glBindTexture", u, u),
                         entry("glTexImage2D", u, i, i, i, i, i, u, u, ctypes.c_void_p),
                         entry("glGetTexImage", u, i, u, u, ctypes.c_void_p))
    return _entry_points


def level_count(size: tuple[int, int]) -> int:
    """Levels of a full chain down to 1×1 (what glGenerateMipmap allocates)."""
    return int(np.floor(np.log2(max(size)))) + 1


def allocate_levels(ctx: moderngl.Context, tex: moderngl.Texture):
    """Give ``tex`` (RGBA float32) storage for every level of its chain (contents
    undefined until ``BoxMips.build``)."""
    if tex.components != 4 or tex.dtype != "f4":
        raise ValueError(f"box mips need an RGBA float32 texture, not {tex.components}×{tex.dtype}")
    active, bind, image, _ = _gl()
    active(GL_TEXTURE0 + ctx.default_texture_unit)  # moderngl's scratch unit: it rebinds
    bind(GL_TEXTURE_2D, tex.glo)
    w, h = tex.size
    for level in range(1, level_count(tex.size)):
        image(GL_TEXTURE_2D, level, GL_RGBA32F, max(w >> level, 1), max(h >> level, 1), 0,
              GL_RGBA, GL_FLOAT, None)
    bind(GL_TEXTURE_2D, 0)


def read_level(ctx: moderngl.Context, tex: moderngl.Texture, level: int) -> np.ndarray:
    """Level ``level`` of an RGBA float32 texture as (h, w, 4) (moderngl reads only the
    levels it generated itself)."""
    active, bind, _, get = _gl()
    w, h = max(tex.size[0] >> level, 1), max(tex.size[1] >> level, 1)
    out = np.empty((h, w, 4), np.float32)
    ctx.finish()
    active(GL_TEXTURE0 + ctx.default_texture_unit)
    bind(GL_TEXTURE_2D, tex.glo)
    get(GL_TEXTURE_2D, level, GL_RGBA, GL_FLOAT, out.ctypes.data)
    bind(GL_TEXTURE_2D, 0)
    return out


class BoxMips:
    """Builds the box mip chain of RGBA float32 textures; allocates each texture's levels
    on first sight. Owned by a pass; the program belongs to the ProgramCache."""

    def __init__(self, ctx: moderngl.Context, programs):
        self.ctx = ctx
        self.program = programs.compute(SHADER)
        self._allocated: list = []     # the textures whose levels exist (GL reuses names)

    def prepare(self, textures):
        """Allocate the levels of textures not seen before (before anything renders into
        them, so no attached texture is re-specified while its framebuffer is in use)."""
        textures = list(textures)
        self._allocated = [t for t in self._allocated if not _released(t)]
        for tex in textures:
            if not any(tex is t for t in self._allocated):
                allocate_levels(self.ctx, tex)
                self._allocated.append(tex)

    def build(self, textures):
        textures = list(textures)
        self.prepare(textures)
        for tex in textures:
            w, h = tex.size
            for level in range(1, level_count(tex.size)):
                dw, dh = max(w >> level, 1), max(h >> level, 1)
                tex.bind_to_image(Image.MIP_SRC, read=True, write=False, level=level - 1)
                tex.bind_to_image(Image.MIP_DST, read=False, write=True, level=level)
                self.program.run((dw + BOX_MIP_GROUP - 1) // BOX_MIP_GROUP,
                                 (dh + BOX_MIP_GROUP - 1) // BOX_MIP_GROUP, 1)
                self.ctx.memory_barrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT)
        self.ctx.memory_barrier(GL_TEXTURE_FETCH_BARRIER_BIT)

    def release(self):
        self._allocated = []


def _released(tex) -> bool:
    return type(tex.mglo).__name__ == "InvalidObject"     # moderngl's released object


def box_level(level: np.ndarray) -> np.ndarray:
    """Numpy twin of box_mip.comp: the next level of an (h, w, c) array (box mean of 2×2,
    a dimension of 1 stays 1)."""
    h, w = level.shape[:2]
    if h > 1:
        level = 0.5 * (level[0:h - h % 2:2] + level[1:h:2])
    if w > 1:
        level = 0.5 * (level[:, 0:w - w % 2:2] + level[:, 1:w:2])
    return level
