// One bounce of a light off the opaque surfaces it lights (numpy twin:
// delegate/shading/bounce.py): the irradiance at x (normal n) from every texel of the
// light's reflective shadow map (rsm_capture.frag), each a Lambertian emitter of power P
// at its power-weighted position and normal, E = P·cos_e·cos_r/(π d²) (no visibility),
// gathered as the capture's walk is: at each mip level the 3×3 texels around x's
// projection, each weighted by the share the finer levels did not visit, so the whole map
// counts once and far texels count in bulk.
#ifndef HDJADE_RSM_GLSL
#define HDJADE_RSM_GLSL
#include "include/common.glsl"

layout(binding = UNIT_RSM_POSITION) uniform sampler2D u_rsm_position;   // Σ w·x, Σ w (mips)
layout(binding = UNIT_RSM_NORMAL) uniform sampler2D u_rsm_normal;       // Σ w·n (mips)
layout(binding = UNIT_RSM_POWER) uniform sampler2D u_rsm_power;         // Σ power (mips)
uniform mat4 u_rsm_clip_from_world[MAX_LIGHTS];
uniform float u_rsm_texel[MAX_LIGHTS];     // world units per level-0 texel (at the focus)
uniform vec3 u_rsm_axis_u[MAX_LIGHTS];     // world step of one level-0 texel along u
uniform vec3 u_rsm_axis_v[MAX_LIGHTS];     // ... along v
uniform int u_rsm_levels;
uniform int u_rsm_size;                    // texels per tile side

vec3 rsm_irradiance(int slot, vec3 x, vec3 n) {
    vec4 clip = u_rsm_clip_from_world[slot] * vec4(x, 1.0);
    vec2 p = (clip.xy / clip.w * 0.5 + 0.5) * float(u_rsm_size);
    vec3 e = vec3(0.0);
    float texel0 = u_rsm_texel[slot];
    vec2 covered_lo = vec2(0.0), covered_hi = vec2(0.0);
    for (int l = 0; l < u_rsm_levels; ++l) {
        int size = u_rsm_size >> l;
        float floor2 = texel0 * texel0 * float(1 << (2 * l));
        ivec2 c = clamp(ivec2(floor(p / float(1 << l))), ivec2(0), ivec2(size - 1));
        ivec2 origin = ivec2(slot * size, 0);
        for (int k = 0; k < 9; ++k) {
            ivec2 t = c + ivec2(k % 3, k / 3) - 1;
            if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, ivec2(size))))
                continue;
            // the share the finer levels did not visit, at the centroid of that share
            // (power taken uniform within the texel): power handed between levels stays
            // in place, so the bounce moves smoothly as x does
            vec2 lo = max(vec2(t), covered_lo), hi = min(vec2(t + 1), covered_hi);
            vec2 overlap = max(hi - lo, vec2(0.0));
            float covered = l > 0 ? overlap.x * overlap.y : 0.0;
            float keep = 1.0 - covered;
            vec4 w = texelFetch(u_rsm_position, origin + t, l);
            if (!(w.w > 0.0) || !(keep > 1e-6)) continue;
            vec2 centre = vec2(t) + 0.5;
            vec2 shift = covered > 0.0 ? (centre - covered * (lo + hi) * 0.5) / keep - centre
                                       : vec2(0.0);
            shift *= float(1 << l);
            vec3 xi = w.xyz / w.w + shift.x * u_rsm_axis_u[slot] + shift.y * u_rsm_axis_v[slot];
            vec3 ni = texelFetch(u_rsm_normal, origin + t, l).xyz / w.w;
            vec3 power = texelFetch(u_rsm_power, origin + t, l).rgb
                         * (float(1 << (2 * l)) * keep);
            vec3 d = x - xi;
            float d2 = max(dot(d, d), floor2);
            float cosines = max(dot(ni, d), 0.0) * max(-dot(n, d), 0.0);
            e += power * (cosines * INV_PI / (d2 * d2));
        }
        covered_lo = vec2(c - 1) * 0.5;
        covered_hi = vec2(c + 2) * 0.5;
    }
    return e;
}

#endif
