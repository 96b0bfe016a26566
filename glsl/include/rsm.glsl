// One bounce of a light off the opaque surfaces it lights (numpy twin:
// delegate/shading/bounce.py): the irradiance at x (normal n) from every texel of the
// light's reflective shadow map (rsm_capture.frag), each a Lambertian emitter of power P
// at its power-weighted position and normal, E = P·cos_e·cos_r/(π d²) (no visibility),
// gathered over the mip levels: at each the RSM_BLOCK² texels around x's projection, less what
// the finer levels visited in them, so the whole map counts once and far texels in bulk.
#ifndef HDJADE_RSM_GLSL
#define HDJADE_RSM_GLSL
#include "include/common.glsl"

layout(binding = UNIT_RSM_POSITION) uniform sampler2D u_rsm_position;   // Σ w·x, Σ w (mips)
layout(binding = UNIT_RSM_NORMAL) uniform sampler2D u_rsm_normal;       // Σ w·n (mips)
layout(binding = UNIT_RSM_POWER) uniform sampler2D u_rsm_power;         // Σ power (mips)
uniform mat4 u_rsm_clip_from_world[MAX_LIGHTS];
uniform float u_rsm_texel[MAX_LIGHTS];     // world units per level-0 texel (at the focus)
uniform int u_rsm_levels;
uniform int u_rsm_size;                    // texels per tile side

#define RSM_BLOCK 5                        // texels per side visited at every level: the
                                           // near field stays ≥ 2 texels off (a remainder's
                                           // centroid then stands for it)
#define RSM_BINS ((RSM_BLOCK + 1) / 2)     // the block's parents per side
const float RSM_REMAINDER = 1e-3;          // share of a texel's weight below which what
                                           // the finer level left of it counts as none

// The walk subtracts from each coarse texel exactly what the finer level visited inside
// it (each visited texel's sums kept in its parent's bin): the power is far from uniform
// within a texel (a shadow, an edge), and a uniform share counts the near field twice.
vec3 rsm_irradiance(int slot, vec3 x, vec3 n) {
    vec4 clip = u_rsm_clip_from_world[slot] * vec4(x, 1.0);
    vec2 p = (clip.xy / clip.w * 0.5 + 0.5) * float(u_rsm_size);
    vec3 e = vec3(0.0);
    float texel0 = u_rsm_texel[slot];
    vec4 bin_pos[RSM_BINS * RSM_BINS];     // per parent of the finer block: Σ w·x, Σ w
    vec3 bin_power[RSM_BINS * RSM_BINS], bin_normal[RSM_BINS * RSM_BINS];
    ivec2 bin_base = ivec2(0);
    for (int l = 0; l < u_rsm_levels; ++l) {
        int size = u_rsm_size >> l;
        float scale = float(1 << (2 * l));
        float floor2 = texel0 * texel0 * scale;
        ivec2 c = ivec2(floor(p / float(1 << l)));
        ivec2 origin = ivec2(slot * size, 0);
        vec4 next_pos[RSM_BINS * RSM_BINS];
        vec3 next_power[RSM_BINS * RSM_BINS], next_normal[RSM_BINS * RSM_BINS];
        ivec2 next_base = (c - RSM_BLOCK / 2) >> 1;
        for (int b = 0; b < RSM_BINS * RSM_BINS; ++b) {
            next_pos[b] = vec4(0.0);
            next_power[b] = vec3(0.0);
            next_normal[b] = vec3(0.0);
        }
        for (int k = 0; k < RSM_BLOCK * RSM_BLOCK; ++k) {
            ivec2 t = c + ivec2(k % RSM_BLOCK, k / RSM_BLOCK) - RSM_BLOCK / 2;
            if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, ivec2(size))))
                continue;
            vec4 pos = texelFetch(u_rsm_position, origin + t, l) * scale;
            vec3 power = texelFetch(u_rsm_power, origin + t, l).rgb * scale;
            vec3 nrm = texelFetch(u_rsm_normal, origin + t, l).xyz * scale;
            ivec2 up = (t >> 1) - next_base;
            int nb = up.x + RSM_BINS * up.y;
            next_pos[nb] += pos;
            next_power[nb] += power;
            next_normal[nb] += nrm;
            float whole = pos.w;
            if (l > 0) {
                ivec2 own = t - bin_base;
                if (all(greaterThanEqual(own, ivec2(0))) && all(lessThan(own, ivec2(RSM_BINS)))) {
                    int ob = own.x + RSM_BINS * own.y;
                    pos -= bin_pos[ob];
                    power -= bin_power[ob];
                    nrm -= bin_normal[ob];
                }
            }
            if (!(pos.w > RSM_REMAINDER * whole))
                continue;
            vec3 d = x - pos.xyz / pos.w;
            float d2 = max(dot(d, d), floor2);
            float cosines = max(dot(nrm / pos.w, d), 0.0) * max(-dot(n, d), 0.0);
            e += max(power, vec3(0.0)) * (cosines * INV_PI / (d2 * d2));
        }
        for (int b = 0; b < RSM_BINS * RSM_BINS; ++b) {
            bin_pos[b] = next_pos[b];
            bin_power[b] = next_power[b];
            bin_normal[b] = next_normal[b];
        }
        bin_base = next_base;
    }
    return e;
}

#endif
