"""Uniform upload: a name the program's source does not declare is an error; one it
declares but the driver optimised away is skipped."""

from __future__ import annotations

import moderngl
import numpy as np

from ..errors import HdJadeError


class UniformError(HdJadeError):
    """A pass set a uniform its program does not declare (a misspelt or stale name)."""


def set_uniforms(program: moderngl.Program, values: dict[str, object]):
    """Arrays are lists (or bytes): the driver may keep only a prefix of an array whose
    later elements the shader never reads at a constant index (an unrolled loop), so the
    value is cut to the program's array length. (``program.get``, not ``name in program``:
    moderngl's Program has no ``__contains__``, so ``in`` walks every member.)"""
    get = program.get
    info = getattr(program, "extra", None)
    for name, value in values.items():
        member = get(name, None)
        if member is None:
            if info is not None and name not in info.declared:
                raise UniformError(f"{info.label}: no uniform {name!r} is declared")
            continue
        n = getattr(member, "array_length", 1) or 1
        if isinstance(value, (bytes, bytearray)):
            member.write(value[: n * member.element_size] if n * member.element_size < len(value)
                         else value)
        elif isinstance(value, np.ndarray):
            member.write(np.ascontiguousarray(value, dtype="f4").tobytes())
        elif isinstance(value, list):
            member.value = value[0] if n == 1 else value[:n]
        else:
            member.value = value


def mat4_bytes(m: np.ndarray) -> bytes:
    """Column-vector numpy matrix → GLSL column-major mat4 bytes."""
    return np.ascontiguousarray(np.asarray(m).T, dtype="f4").tobytes()


GL_CLIP_DISTANCE0 = 0x3000
TILE_CLIP_PLANES = 4  # clip_to_tile() writes gl_ClipDistance[0..3]


class tile_clipping:
    """Context manager enabling the four clip planes the atlas-tiling shaders write."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx

    def __enter__(self):
        for i in range(TILE_CLIP_PLANES):
            self.ctx.enable_direct(GL_CLIP_DISTANCE0 + i)

    def __exit__(self, *exc):
        for i in range(TILE_CLIP_PLANES):
            self.ctx.disable_direct(GL_CLIP_DISTANCE0 + i)
