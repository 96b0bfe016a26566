// The glow's bounce for the tsm model at the vertices (tsm_vertex_glow.comp with
// TSM_GLOW_BOUNCE; numpy twin: delegate/shading/tsm.py glow_bounce).
#ifndef HDJADE_TSM_GLOW_BOUNCE_GLSL
#define HDJADE_TSM_GLOW_BOUNCE_GLSL
#include "include/translucency_tsm.glsl"

// The glow capture (passes/tsm_vertex_glow.py, tsm_glow_splat.vert): every vertex facing
// away from the light splatted, from the light's far side, with the power its glow (and
// the lit surfaces' bounce) sends out. tsm_glow_bounce gathers it as a second bounce — the
// glow of unlit parts lighting other parts (coils, folds) — over the same 3×3-per-level
// walk, from level 0 (the receiver's own patch gives cos ≈ 0 at both ends; a facing part
// may lie right there), one bounce, no visibility. Unlike tsm_gather's walk it subtracts
// from each coarse texel exactly what the finer level visited inside it (each visited
// texel's sums kept in its parent's bin: no extra fetch): the splat's power is far from
// uniform within a texel, and a uniform share double-counts (+25% against the brute-force
// sum on two spheres; the exact walk: within 5% on a splatted floor, 11% on the spheres).
layout(binding = UNIT_GLOW_POSITION) uniform sampler2D u_tsm_glow_position;     // Σ w·x, Σ w (box mips)
layout(binding = UNIT_GLOW_POWER) uniform sampler2D u_tsm_glow_power;        // Σ emitted power rgb (box mips)
layout(binding = UNIT_GLOW_NORMAL) uniform sampler2D u_tsm_glow_normal;       // Σ w·n (box mips)
uniform mat4 u_tsm_glow_clip_from_world;
uniform float u_tsm_glow_texel;            // world units per level-0 texel
const float TSM_GLOW_REMAINDER = 1e-3;     // share of a texel's weight below which what
                                           // the finer level left of it counts as none

vec3 tsm_glow_bounce(vec3 xo, vec3 no, int levels) {
    vec4 clip = u_tsm_glow_clip_from_world * vec4(xo, 1.0);
    vec2 p = (clip.xy / clip.w * 0.5 + 0.5) * float(TSM_SIZE);
    vec3 bounce = vec3(0.0);
    // per parent (2×2 around the finer block's parents): Σ w·x, Σ w; Σ power; Σ w·n
    vec4 bin_pos[4];
    vec3 bin_power[4], bin_normal[4];
    ivec2 bin_base = ivec2(0);
    for (int l = 0; l < levels; ++l) {
        int size = TSM_SIZE >> l;
        float scale = float(1 << (2 * l));
        ivec2 c = ivec2(floor(p / float(1 << l)));
        vec4 next_pos[4];
        vec3 next_power[4], next_normal[4];
        ivec2 next_base = ((c - 1) >> 1);               // parents of this block's texels
        for (int b = 0; b < 4; ++b) {
            next_pos[b] = vec4(0.0);
            next_power[b] = vec3(0.0);
            next_normal[b] = vec3(0.0);
        }
        for (int k = 0; k < TSM_BLOCK_TAPS; ++k) {
            ivec2 t = c + ivec2(k % TSM_BLOCK, k / TSM_BLOCK) - 1;
            if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, ivec2(size))))
                continue;
            vec4 pos = texelFetch(u_tsm_glow_position, t, l) * scale;
            vec3 power = texelFetch(u_tsm_glow_power, t, l).rgb * scale;
            vec3 nrm = texelFetch(u_tsm_glow_normal, t, l).xyz * scale;
            ivec2 up = (t >> 1) - next_base;           // this texel's parent bin
            int nb = up.x + 2 * up.y;
            next_pos[nb] += pos;
            next_power[nb] += power;
            next_normal[nb] += nrm;
            float whole = pos.w;
            if (l > 0) {                               // what the finer block took of it
                ivec2 own = t - bin_base;
                if (all(greaterThanEqual(own, ivec2(0))) && all(lessThan(own, ivec2(2)))) {
                    int ob = own.x + 2 * own.y;
                    pos -= bin_pos[ob];
                    power -= bin_power[ob];
                    nrm -= bin_normal[ob];
                }
            }
            // float32 sums: a remainder within rounding of the whole is nothing (its
            // centroid would be noise)
            if (!(pos.w > TSM_GLOW_REMAINDER * whole))
                continue;
            float floor2 = u_tsm_glow_texel * u_tsm_glow_texel * scale;
            bounce += tsm_bounce(xo, no, pos.xyz / pos.w, nrm / pos.w, max(power, vec3(0.0)),
                                 floor2);
        }
        for (int b = 0; b < 4; ++b) {
            bin_pos[b] = next_pos[b];
            bin_power[b] = next_power[b];
            bin_normal[b] = next_normal[b];
        }
        bin_base = next_base;
    }
    return bounce;
}

#endif
