#version 430
// The glow capture (passes/tsm_vertex_glow.py, include/translucency_tsm.glsl
// tsm_glow_bounce): every vertex of the prims whose glow was gathered at their vertices
// and that faces away from the light, splatted as a point into a capture seen from the
// light's far side, with the power its surface sends out — the glow's exitance M plus the
// lit surfaces' bounce it reflects (the medium's albedo) — times its share of the surface
// area. Points add up (no depth test): power is conserved whatever the viewing angle, and
// hidden emitters count as the bounce's other emitters do (no visibility).
#include "include/common.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 4) in vec4 in_tsm_glow;
layout(location = 5) in vec4 in_tsm_bounce;
layout(location = 6) in float in_area;      // world units² (a third of its triangles')

uniform mat4 u_world_from_object;
uniform mat4 u_normal_from_object;
uniform mat4 u_clip_from_world;             // the far side's orthographic view
uniform vec3 u_to_light;
uniform vec3 u_albedo;                      // the medium's surface albedo (its colour)

out vec3 v_world;
out vec3 v_normal;
out vec3 v_power;

void main() {
    vec4 world = u_world_from_object * vec4(in_position, 1.0);
    vec3 n = normalize(mat3(u_normal_from_object) * in_normal);
    v_world = world.xyz;
    v_normal = n;
    v_power = (in_tsm_glow.rgb + in_tsm_bounce.rgb * u_albedo) * in_area;
    // lit-facing vertices are the main capture's emitters already: outside the clip
    gl_Position = dot(n, u_to_light) < 0.0 ? u_clip_from_world * world : vec4(0.0, 0.0, 2.0, 1.0);
}
