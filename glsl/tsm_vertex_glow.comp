#version 430
// The `tsm` glow at a translucent mesh's vertices, for the forward pass to interpolate
// (passes/tsm_vertex_glow.py): the whole walk of include/translucency_tsm.glsl's
// tsm_gather at each vertex's world position and normal, one run per capture slot (each
// distant light). Run only when the capture or the mesh changed; a static light then
// costs the forward pass no gather at all.
//
// Inputs:  the mesh's vertex buffers as float arrays (3 per vertex), its transform, σ.
// Output:  binding SSBO_GLOW_OUT (the slot's buffer), vec4 glow[2·vertex] = (M, 0), (bounce, 0).
// TSM_GLOW_BOUNCE: a second run adds the glow capture's bounce to the bounce.
// TSM_GLOW_COMBINE: a last run per slot adds its bounce (× its light's diffuse weight),
// for a dome's sample its M × the glow's share at the vertex, and the light's bounce off
// the opaque surfaces (its reflective shadow map, include/rsm.glsl) to the prim's sums
// (binding SSBO_GLOW_COMBINED, three vec4: bounce of all, dome glow, opaque bounce).
#define TSM_NO_FRAGMENT
#include "include/common.glsl"
#include "include/translucency_tsm.glsl"
#ifdef TSM_GLOW_BOUNCE
#include "include/tsm_glow_bounce.glsl"
#endif
#ifdef TSM_GLOW_COMBINE
#include "include/lights.glsl"
#ifdef RSM_ENABLED
#include "include/rsm.glsl"
#endif
uniform int u_rsm_slot;                    // the slot light's reflective shadow map (-1: none)
layout(std430, binding = SSBO_GLOW_COMBINED) buffer Combined { vec4 combined[]; };
uniform bool u_first;                      // the first slot: write, not add
uniform float u_weight;                    // the slot light's inputs:diffuse
uniform int u_light;                       // its index in the frame's layout
uniform bool u_dome;                       // a dome's sample
uniform bool u_shadowed;
uniform bool u_soft;
#endif


layout(local_size_x = TSM_GLOW_GROUP) in;
layout(std430, binding = SSBO_GLOW_POSITIONS) readonly buffer Positions { float positions[]; };
layout(std430, binding = SSBO_GLOW_NORMALS) readonly buffer Normals { float normals[]; };
#if defined(TSM_GLOW_BOUNCE)
// second run: the glow capture's bounce added to the first run's bounce
layout(std430, binding = SSBO_GLOW_OUT) buffer Glow { vec4 glow[]; };
#elif defined(TSM_GLOW_COMBINE)
layout(std430, binding = SSBO_GLOW_OUT) readonly buffer Glow { vec4 glow[]; };
#else
layout(std430, binding = SSBO_GLOW_OUT) writeonly buffer Glow { vec4 glow[]; };
#endif

uniform mat4 u_world_from_object;
uniform mat4 u_normal_from_object;
uniform int u_vertex_count;
uniform int u_slot;                        // the capture slot gathered (one output buffer each)
uniform vec3 u_sigma_s;                    // 1/world unit
uniform vec3 u_sigma_a;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= u_vertex_count)
        return;
    vec3 p = vec3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
    vec3 n = vec3(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]);
    vec3 x = (u_world_from_object * vec4(p, 1.0)).xyz;
    vec3 nw = mat3(u_normal_from_object) * n;
    nw = nw / max(length(nw), 1e-20);
#ifdef TSM_GLOW_BOUNCE
    glow[2 * i + 1].rgb += tsm_glow_bounce(x, nw, u_tsm_levels);
    return;
#endif
#ifdef TSM_GLOW_COMBINE
    vec3 bounce_add = glow[2 * i + 1].rgb * u_weight;
    vec3 dome_add = vec3(0.0);
    if (u_dome) {
        LightSample s = light_sample_of_type(u_light, LIGHT_DISTANT, x);
        float c = dot(nw, s.to_light);
        float lit = 0.0;
        // the capture's own notion (the point is its first surface): where it is, the
        // dome's SH term holds its light
        lit = tsm_entered(u_slot, x, c);
        dome_add = glow[2 * i].rgb * tsm_dome_share(c, lit) * u_weight;
    }
    vec3 rsm_add = vec3(0.0);
#ifdef RSM_ENABLED
    if (u_rsm_slot >= 0)          // the light's bounce off the opaque surfaces (irradiance)
        rsm_add = rsm_irradiance(u_rsm_slot, x, nw) * u_weight;
#endif
    if (u_first) {
        combined[3 * i] = vec4(bounce_add, 0.0);
        combined[3 * i + 1] = vec4(dome_add, 0.0);
        combined[3 * i + 2] = vec4(rsm_add, 0.0);
    } else {
        combined[3 * i].rgb += bounce_add;
        combined[3 * i + 1].rgb += dome_add;
        combined[3 * i + 2].rgb += rsm_add;
    }
    return;
#endif
#if !defined(TSM_GLOW_COMBINE)
    vec3 bounce;
    vec3 to_light = tsm_origin_to_light(u_tsm_origin[u_slot], x);
    vec3 m = tsm_gather(u_slot, tsm_texel(u_slot, x), x, nw, to_light, u_sigma_s, u_sigma_a,
                        -1, true, bounce);
    glow[2 * i] = vec4(m, 0.0);
    glow[2 * i + 1] = vec4(bounce, 0.0);
#endif
}
