#version 430
// Reflective shadow map (Dachsbacher & Stamminger 2005; passes/rsm.py): the opaque prims
// seen from one light, each texel the power its surface reflects (Lambertian: albedo ·
// irradiance at normal incidence · the texel's area across the ray, shadowed) and the
// power-weighted position and normal its mips average. include/rsm.glsl gathers it as the
// light's one bounce onto every surface.
#include "include/common.glsl"
#include "include/lights.glsl"

in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
in vec2 v_uv;

#ifndef RSM_LIGHT_TYPE
#define RSM_LIGHT_TYPE LIGHT_DISTANT
#endif
#ifndef RSM_PERSPECTIVE
#define RSM_PERSPECTIVE 0
#endif
#ifndef RSM_SHADOWED
#define RSM_SHADOWED 0
#endif

uniform mat4 u_clip_from_world;     // the map's view (forward.vert's)
uniform int u_light;                // the light's index in the frame's layout
uniform vec4 u_origin;              // (to-light, 0) directional; (position, 1) local
uniform float u_texel;              // directional: a texel's side (world units); local: its
                                    // side on the image plane at distance 1
uniform float u_tan_half;           // local: tan of the half field
uniform bool u_use_vertex_color;    // the prim's albedo: displayColor, else u_albedo
uniform vec3 u_albedo;
uniform bool u_double_sided;

layout(location = 0) out vec4 out_position;  // w·x, w
layout(location = 1) out vec4 out_normal;    // w·n, -
layout(location = 2) out vec4 out_power;     // reflected power rgb, -

// the texel's area across the ray at x (world units²): texel² or r²·Ω
float texel_area(vec3 x) {
#if RSM_PERSPECTIVE
    vec3 d = x - u_origin.xyz;
    vec4 clip = u_clip_from_world * vec4(x, 1.0);
    vec2 uv = clip.xy / clip.w * u_tan_half;
    float q = 1.0 + dot(uv, uv);
    return dot(d, d) * u_texel * u_texel / (q * sqrt(q));
#else
    return u_texel * u_texel;
#endif
}

void main() {
    vec3 n = normalize(v_normal);
    LightSample ls = light_sample_of_type(u_light, RSM_LIGHT_TYPE, v_world);
    if (u_double_sided && dot(n, ls.to_light) < 0.0) n = -n;
    float visibility = dot(n, ls.to_light) > 0.0 ? 1.0 : 0.0;
#if RSM_SHADOWED
    ShadowTexel st = shadow_texel_of(u_light, RSM_LIGHT_TYPE, true, v_world, n, ls.to_light);
    visibility *= shadow_visibility(st);
#endif
    vec3 albedo = u_use_vertex_color ? v_color.rgb : u_albedo;
    vec3 power = albedo * ls.irradiance * (texel_area(v_world) * visibility);
    float w = (power.r + power.g + power.b) / 3.0;
    out_position = vec4(v_world * w, w);
    out_normal = vec4(n * w, 0.0);
    out_power = vec4(power, 0.0);
}
