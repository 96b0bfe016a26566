"""Which lights the translucent-shadow-map capture serves, and in which slot (GL-free)."""

from __future__ import annotations

from ..lighting.kinds import kind_of
from ..lighting.layout import MAX_LIGHTS

MAX_TSM_SLOTS = MAX_LIGHTS    # capture slots (one atlas tile each): every shaded light
VERTEX_GLOW_SLOTS = 9         # slots whose glow the forward pass reads per vertex (with
                              # position, normal, colour, uv and the three sums: 16
                              # vertex attributes, the most GL guarantees)


def tsm_lights(layout) -> list[int]:
    """Indices of the layout's lights the capture serves: every shaded light — directional
    ones (the camera light included) orthographically, local ones in perspective —
    shadowed or not: a shadowless light's entries are every surface facing it that no
    other translucent surface hides (the capture's own depth test)."""
    return [i for i, light in enumerate(layout.lights)
            if not kind_of(light).ambient][:MAX_TSM_SLOTS]


def glow_attributes_glsl() -> str:
    """``generated/glow_attributes.glsl`` (forward.vert): the per-vertex glow of the first
    TSM_VERTEX_GLOW slots (≤ VERTEX_GLOW_SLOTS) and the three sums (every slot's bounce,
    a dome's samples' glow, the opaque surfaces' bounce), and ``copy_glow_attributes``
    passing them on."""
    first = 4                                        # after position, normal, colour, uv
    lines = []
    for k in range(VERTEX_GLOW_SLOTS):
        lines += [f"#if TSM_VERTEX_GLOW > {k}",
                  f"layout(location = {first + k}) in vec4 in_tsm_glow{k};", "#endif"]
    last = first + VERTEX_GLOW_SLOTS
    lines += [f"layout(location = {last}) in vec4 in_tsm_bounce_all;",
              f"layout(location = {last + 1}) in vec4 in_tsm_dome;",
              f"layout(location = {last + 2}) in vec4 in_tsm_rsm;",
              "out vec3 v_tsm_glow[TSM_VERTEX_GLOW > 0 ? TSM_VERTEX_GLOW : 1];",
              "out vec3 v_tsm_bounce_all;", "out vec3 v_tsm_dome;", "out vec3 v_tsm_rsm;",
              "void copy_glow_attributes() {"]
    for k in range(VERTEX_GLOW_SLOTS):
        lines += [f"#if TSM_VERTEX_GLOW > {k}", f"    v_tsm_glow[{k}] = in_tsm_glow{k}.rgb;",
                  "#endif"]
    lines += ["#if TSM_VERTEX_GLOW == 0", "    v_tsm_glow[0] = vec3(0.0);", "#endif",
              "    v_tsm_bounce_all = in_tsm_bounce_all.rgb;", "    v_tsm_dome = in_tsm_dome.rgb;",
              "    v_tsm_rsm = in_tsm_rsm.rgb;",
              "}"]
    return "\n".join(lines) + "\n"
