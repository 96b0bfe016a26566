#version 430
// Deferred shading, pass 2: one full-screen pass over the supersampled G-buffer
// (gbuffer.frag) runs the forward pass's light loop once per covered sample and writes
// the forward attachments exactly as forward.frag would.
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/surface.glsl"
#include "include/light_loop.glsl"
#include "include/forward_outputs.glsl"

layout(binding = UNIT_GBUFFER_POSITION) uniform sampler2D u_g_position;
layout(binding = UNIT_GBUFFER_NORMAL) uniform sampler2D u_g_normal;
layout(binding = UNIT_GBUFFER_ALBEDO) uniform sampler2D u_g_albedo;
layout(binding = UNIT_GBUFFER_SPECULAR) uniform sampler2D u_g_specular;
layout(binding = UNIT_GBUFFER_START) uniform sampler2D u_g_start;
uniform vec3 u_eye;                 // world camera position (perspective)
uniform vec3 u_view_dir;            // world view direction (orthographic)
uniform bool u_orthographic;

// The frame's prims in G-buffer order (passes/deferred.py): material inputs the light loop
// reads per prim, and the prim id of the primId AOV.
struct PrimRecord {
    vec4 sigma_s_ior;      // σs (1/world unit), ior
    vec4 sigma_a_base;     // σa (1/world unit), first SH coefficient
    vec4 flags_id;         // has_specular, translucent, prim id, medium surface
    vec4 extra;            // self-view F, receives the opaque surfaces' bounce, -, -
};
layout(std140, binding = UBO_PRIM_TABLE) uniform PrimTable {
    PrimRecord prims[MAX_DEFERRED_PRIMS];
};

void main() {
    // runs only where a surface was drawn: the pass depth-tests against the G-buffer's
    // depth (passes/deferred.py), the cleared targets keep the empty samples
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 g3 = texelFetch(u_g_specular, p, 0);
    vec4 g0 = texelFetch(u_g_position, p, 0);
    vec4 g1 = texelFetch(u_g_normal, p, 0);
    vec4 g2 = texelFetch(u_g_albedo, p, 0);
    vec4 g4 = texelFetch(u_g_start, p, 0);
    PrimRecord prim = prims[int(g0.w)];
    vec3 x = g0.xyz;
    vec3 v = u_orthographic ? -u_view_dir : normalize(u_eye - x);
    SurfacePoint sp = SurfacePoint(x, g1.xyz, v, g2.rgb, g3.rgb, g2.a,
                                   prim.flags_id.x > 0.5, prim.flags_id.y > 0.5, prim.flags_id.w > 0.5,
                                   prim.sigma_s_ior.xyz, prim.sigma_a_base.xyz,
                                   prim.sigma_s_ior.w, int(prim.sigma_a_base.w),
                                   prim.extra.x, prim.extra.y > 0.5);
    LightTotals t = shade_lights(sp, g4.rgb);
    write_outputs(t, sp.n, g1.a, g4.a, prim.flags_id.z, false);
}
