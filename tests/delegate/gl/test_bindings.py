"""The binding table (delegate/gl/bindings.py): every unit and buffer binding within what
GL gives, none on moderngl's scratch unit, and the shaders see the same numbers."""

import pytest

from delegate.gl import bindings as B

pytestmark = pytest.mark.gl


def test_units_fit_the_context_and_avoid_its_scratch_unit(ctx):
    limit = ctx.info["GL_MAX_TEXTURE_IMAGE_UNITS"]
    assert B.SCRATCH_UNIT == ctx.default_texture_unit
    for name, unit in B.Unit.__members__.items():
        assert 0 <= unit < limit, name
        assert unit != B.SCRATCH_UNIT, name
    assert max(B.Ssbo) < ctx.info["GL_MAX_SHADER_STORAGE_BUFFER_BINDINGS"]
    assert max(B.Ubo) < ctx.info["GL_MAX_UNIFORM_BUFFER_BINDINGS"]


def test_units_repeat_only_within_the_resolve_pass():
    """The frame's textures stay bound together: only the resolve pass's (which runs
    alone) may reuse a unit."""
    seen = {}
    for name, unit in B.Unit.__members__.items():
        if name.startswith("RESOLVE_") or name == "DOME_TEXTURE":
            continue
        assert unit not in seen, (name, seen.get(unit))
        seen[int(unit)] = name
    material = range(B.Unit.MATERIAL_FIRST, B.Unit.MATERIAL_FIRST + B.MATERIAL_TEXTURE_SLOTS)
    assert not set(material) & {int(u) for n, u in B.Unit.__members__.items()
                                if n != "MATERIAL_FIRST" and not n.startswith("RESOLVE_")
                                and n != "DOME_TEXTURE"}


def test_the_defines_hold_every_binding_and_constant():
    d = B.glsl_defines()
    for name, unit in B.Unit.__members__.items():
        assert d[f"UNIT_{name}"] == int(unit)
    assert d["SSBO_INSTANCES"] == B.Ssbo.INSTANCES and d["UBO_PRIM_TABLE"] == B.Ubo.PRIM_TABLE
    assert d["SHADOW_FAR_METRIC"] == B.SHADOW_FAR_METRIC
    assert d["SH_BLOCK_VEC4S"] * 16 == B.SH_BLOCK_BYTES
    assert d["LIGHT_DISTANT"] == 0
