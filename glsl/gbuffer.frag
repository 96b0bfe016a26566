#version 430
// Deferred shading, pass 1: the surface of every opaque prim (the forward pass's own
// surface evaluation) into the G-buffer; deferred.frag then lights each sample once.
// On a software rasterizer the light loop would otherwise run per covered 4×4 block of
// every (often sub-pixel) triangle, not per sample.
#include "include/common.glsl"
#include "include/surface_eval.glsl"

uniform float u_prim_slot;          // this draw's record in the frame's prim table

layout(location = 0) out vec4 g_position;   // world x, prim slot
layout(location = 1) out vec4 g_normal;     // n, alpha
layout(location = 2) out vec4 g_albedo;     // diffuse albedo, roughness
layout(location = 3) out vec4 g_specular;   // f0, 1 (covered)
layout(location = 4) out vec4 g_start;      // direct_start, window depth

void main() {
    float alpha;
    vec3 direct_start;
    SurfacePoint sp = evaluate_surface(alpha, direct_start);
    g_position = vec4(sp.x, u_prim_slot);
    g_normal = vec4(sp.n, alpha);
    g_albedo = vec4(sp.diffuse_albedo, sp.roughness);
    g_specular = vec4(sp.f0, 1.0);
    g_start = vec4(direct_start, gl_FragCoord.z);
}
