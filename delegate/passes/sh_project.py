"""SH projection pass: accumulation atlas → 9 RGB SH coefficients per light, on the GPU.

Reads the atlas written by the accumulation pass (layout in ``glsl/include/cube_faces.glsl``
and ``delegate/shading/sh.py``), runs ``glsl/sh_project.comp`` with one work group per
light band, and leaves the coefficients in an SSBO for the forward pass to bind:
std430 ``vec4 coefficients[light·9 + k]`` (rgb in .xyz, .w = 0), k in sh.py's order.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..gl.bindings import Ssbo, Unit
from ..shading.sh import SH_COEFFICIENT_COUNT

SHADER = "sh_project.comp"
GROUP_SIZE = 256            # invocations per work group (a power of two)
VEC4_BYTES = 16


def coefficient_buffer_size(light_count: int) -> int:
    """Bytes of the coefficient SSBO for ``light_count`` lights."""
    return light_count * SH_COEFFICIENT_COUNT * VEC4_BYTES


class ShProjectPass:
    """Projects each light band of an atlas onto SH with the exact texel solid angle.

    Called by the renderer after the accumulation pass, once per object whose atlas
    changed. Owns a compiled program (through the ProgramCache, which frees it) and a
    nearest-filter sampler object, freed by ``release()``. Buffers returned by ``run``
    belong to the caller unless the caller passed them in as ``out``.
    """

    def __init__(self, ctx: moderngl.Context, programs):
        self.ctx = ctx
        self.program = programs.compute(SHADER, {"SH_PROJECT_GROUP_SIZE": GROUP_SIZE})
        # texelFetch ignores filtering, but a sampler with no mipmap filter keeps the
        # texture complete whatever min filter its owner set
        self.sampler = ctx.sampler(filter=(moderngl.NEAREST, moderngl.NEAREST),
                                   repeat_x=False, repeat_y=False)

    def run(self, atlas_texture: moderngl.Texture, face_size: int, light_count: int,
            out: moderngl.Buffer | None = None, bands: range | None = None) -> moderngl.Buffer:
        """Project ``light_count`` bands of ``atlas_texture`` (6N × N·L, float colour), or
        only the contiguous ``bands`` (the others' coefficients in ``out`` are kept).

        Returns ``out`` (which must hold ``coefficient_buffer_size(light_count)`` bytes)
        or a new buffer the caller releases. Issues a memory barrier, so the result can
        be bound as an SSBO or read back at once.
        """
        expected = (6 * face_size, face_size * light_count)
        if light_count < 1 or face_size < 1 or atlas_texture.size[0] != expected[0] \
                or atlas_texture.size[1] < expected[1]:
            raise ValueError(f"atlas of size {atlas_texture.size} does not hold {light_count} "
                             f"light bands of {face_size}² faces (needs {expected})")
        size = coefficient_buffer_size(light_count)
        if out is None:
            out = self.ctx.buffer(reserve=size)
        elif out.size < size:
            raise ValueError(f"coefficient buffer of {out.size} bytes, {size} needed")
        atlas_texture.use(location=Unit.SH_ATLAS)
        self.sampler.use(location=Unit.SH_ATLAS)
        self.program["u_face_size"] = face_size
        bands = bands if bands is not None else range(light_count)
        if "u_first_band" in self.program:
            self.program["u_first_band"] = bands.start
        out.bind_to_storage_buffer(Ssbo.SH_OUT)
        self.program.run(group_x=len(bands))
        self.sampler.clear(location=Unit.SH_ATLAS)
        self.ctx.memory_barrier()
        return out

    @staticmethod
    def read(buffer: moderngl.Buffer, light_count: int) -> np.ndarray:
        """Coefficients as float32 (light_count, 9, 3) (a GPU→CPU copy: tests and stats)."""
        data = np.frombuffer(buffer.read(size=coefficient_buffer_size(light_count)),
                             dtype=np.float32)
        return data.reshape(light_count, SH_COEFFICIENT_COUNT, 4)[:, :, :3].copy()

    def release(self):
        """Frees the sampler; the program belongs to the ProgramCache."""
        if self.sampler is not None:
            self.sampler.release()
            self.sampler = None
