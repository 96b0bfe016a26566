"""GL fixtures for the shading tests. The context is tests/conftest.py's (created once per
session; ``ctx`` checks for GL errors after each test); this adds a ProgramCache per
module and ``glsl_eval``, which runs an include function through the test harness
``tests/glsl/eval_functions.comp`` so each GLSL function is compared with its numpy twin."""

from __future__ import annotations

import numpy as np
import pytest

HARNESS = "../tests/glsl/eval_functions.comp"  # relative to glsl/, so its includes resolve
HARNESS_FUNCS = {"cube_face_direction": (0, 1, 1), "sh_basis": (1, 1, 3),
                 "sh_irradiance": (2, 1, 1), "texel_solid_angle": (3, 1, 1),
                 "refract_light": (4, 2, 1), "fresnel": (5, 1, 1), "attenuation": (6, 3, 1),
                 "round_to_half": (7, 1, 1), "medium_h": (8, 2, 1), "medium_brdf": (9, 2, 1),
                 "slab_factor": (10, 3, 1), "tsm_kernel": (11, 6, 1), "tsm_gather": (12, 5, 2),
                 "slab_transmission": (13, 3, 1), "tsm_closure": (14, 1, 1)}
HARNESS_GROUP_SIZE = 64


@pytest.fixture
def programs(ctx, program_cache):
    """The module's ProgramCache on the session context (``ctx`` checks GL errors)."""
    return program_cache


@pytest.fixture
def glsl_eval(ctx, programs):
    """``glsl_eval(func, inputs (M, in_vec4s, 4), coefficients=None, **defines)`` →
    float64 outputs (M, out_vec4s, 4) computed by the GLSL function."""
    released = []

    def run(func, inputs, coefficients=None, **defines):
        code, in_vec4s, out_vec4s = HARNESS_FUNCS[func]
        data = np.ascontiguousarray(inputs, dtype=np.float32).reshape(-1, in_vec4s, 4)
        count = len(data)
        shader = programs.compute(HARNESS, {"FUNC": code, "IN_VEC4S": in_vec4s,
                                            "OUT_VEC4S": out_vec4s, **defines})
        coeffs = np.zeros((9, 4), np.float32)
        if coefficients is not None:
            coeffs[:, :3] = coefficients
        buffers = [ctx.buffer(data.tobytes()), ctx.buffer(reserve=count * out_vec4s * 16),
                   ctx.buffer(coeffs.tobytes())]
        released.extend(buffers)
        for binding, buffer in enumerate(buffers):
            buffer.bind_to_storage_buffer(binding)
        shader["u_count"] = count
        shader.run(group_x=(count + HARNESS_GROUP_SIZE - 1) // HARNESS_GROUP_SIZE)
        ctx.memory_barrier()
        out = np.frombuffer(buffers[1].read(), np.float32).reshape(count, out_vec4s, 4)
        return out.astype(np.float64)

    yield run
    for buffer in released:
        buffer.release()
