// The forward pass's light loop: every light in one pass, unrolled over LIGHT_COUNT (a
// define, 0..MAX_LIGHTS) with each light's type and shadowed flag as constants
// (LIGHT<k>_TYPE, LIGHT<k>_SHADOWED; FIRST_SHADOWED_LIGHT gives the thickness AOV), so
// the compiler keeps only the code each light needs: a software rasterizer executes both
// sides of every branch, and reads uniforms at a dynamic index per SIMD lane.
#ifndef HDJADE_LIGHT_LOOP_GLSL
#define HDJADE_LIGHT_LOOP_GLSL
#include "include/lights.glsl"
#include "include/surface.glsl"
#include "include/direct_term.glsl"
#include "include/translucency_terms.glsl"
#ifdef TSM_ENABLED
#include "include/translucency_tsm.glsl"
#endif

#ifndef LIGHT_COUNT
#define LIGHT_COUNT MAX_LIGHTS
#endif
// the translucent-shadow-map slot of each light (-1: none; passes/tsm_capture.py)
#ifndef LIGHT0_TSM
#define LIGHT0_TSM -1
#endif
#ifndef LIGHT1_TSM
#define LIGHT1_TSM -1
#endif
#ifndef LIGHT2_TSM
#define LIGHT2_TSM -1
#endif
#ifndef LIGHT3_TSM
#define LIGHT3_TSM -1
#endif
#ifndef LIGHT4_TSM
#define LIGHT4_TSM -1
#endif
#ifndef LIGHT5_TSM
#define LIGHT5_TSM -1
#endif
#ifndef LIGHT6_TSM
#define LIGHT6_TSM -1
#endif
#ifndef LIGHT7_TSM
#define LIGHT7_TSM -1
#endif

struct LightTotals {
    vec3 direct;          // outgoing radiance of the direct term
    vec3 trans;           // outgoing radiance of the translucency term
    float thickness;      // d of the first shadowed light (the thickness AOV)
    bool thickness_set;
};

#ifdef TSM_ENABLED
// Single scattering toward the eye (Jensen et al. 2001, L⁽¹⁾, isotropic phase,
// index-matched): L = E·σ_s/(4π)·∫ e^(−σ_t(d_in(y) + s)) ds along the view ray inside,
// y = x − v·s, d_in(y) the light's path through matter to y: both from the capture, and
// y counts only inside the first segment of matter along the light there (between the
// entry and the nearest back face: a thin part's view ray leaves it); TSM_SS_SAMPLES
// midpoints of geometric bins. Weighted by the glow's share (1 where the surface term is off). Numpy twin:
// shading/tsm.py single_scatter.
vec3 single_scatter_along_view(int slot, SurfacePoint sp, LightSample s, float lit) {
    float cos_l = dot(sp.n, s.to_light);
    float share = 1.0 - lit * smoothstep(0.0, TSM_LIT_COSINE, cos_l);
    vec3 st = sp.sigma_s + sp.sigma_a;
    // midpoints of TSM_SS_SAMPLES bins over s ∈ [0, TSM_SS_REACH / σ_t,min] (where the
    // clearest channel's e^(−σ_t s) has fallen to e^(−TSM_SS_REACH)); the bins grow
    // geometrically from TSM_SS_FIRST / σ_t,max, so the most absorbed channel is resolved too
    float t_min = max(min(st.r, min(st.g, st.b)), 1e-12);
    float t_max = max(max(st.r, max(st.g, st.b)), t_min);
    float reach = TSM_SS_REACH / t_min;
    float first = min(TSM_SS_FIRST / t_max, reach / float(TSM_SS_SAMPLES));
    float q = pow(reach / first, 1.0 / float(TSM_SS_SAMPLES - 1));
    vec3 sum = vec3(0.0);
    float lo = 0.0, hi = first;
    for (int k = 0; k < TSM_SS_SAMPLES; ++k) {
        float depth = 0.5 * (lo + hi);
        float din = tsm_depth_inside(slot, sp.x - sp.v * depth, s.to_light);
        if (din >= 0.0)
            sum += exp(-st * (din + depth)) * (hi - lo);
        lo = hi;
        hi *= q;
    }
    return s.irradiance * sp.sigma_s * (0.25 * INV_PI) * sum * share;
}
#endif

// Per light: the thickness always (one shadow tap), the filtered visibility only on faces
// the light reaches (where the direct term uses it). ``tsm_slot`` ≥ 0: the light's glow is
// the translucent shadow map's (include/translucency_tsm.glsl, everywhere on the prim);
// otherwise the selected term, only where light travelled through matter (d > 0: the
// term vanishes at d = 0 in every mode).
void shade_light(int i, int type, bool shadowed, int tsm_slot, SurfacePoint sp,
                 inout LightTotals t) {
    LightSample s = light_sample_of_type(i, type, sp.x);
    ShadowTexel st = shadow_texel_of(i, type, shadowed, sp.x, sp.n, s.to_light);
    float d = shadow_thickness(st);
    if (i == FIRST_SHADOWED_LIGHT) {
        t.thickness = d;
        t.thickness_set = true;
    }
#ifdef TSM_ENABLED
    vec3 tsm_centre = vec3(0.0);
    if (tsm_slot >= 0)                       // a constant: uniform control flow
        tsm_centre = tsm_walk_centre(tsm_slot, sp.x);
#endif
    float visibility = 0.0;
    if (dot(sp.n, s.to_light) > 0.0) {
        visibility = shadow_visibility(st);
        vec3 keep = vec3(1.0);
#ifdef TSM_ENABLED
        if (tsm_slot >= 0 && sp.translucent && sp.medium_surface)
            keep = tsm_surface_keep(tsm_slot, sp);
#endif
        add_direct_term(i, sp, s, visibility, keep, t.direct);
    }
#ifdef TSM_ENABLED
    if (tsm_slot >= 0) {
        if (sp.translucent) {
            vec3 glow = translucency_tsm(tsm_slot, sp, s.to_light, visibility, tsm_centre);
            // single scattering of the light that reached the view ray through matter
            // (unlit points: on lit ones the surface term holds it)
#if TSM_SINGLE_SCATTER
            if (dot(sp.n, s.to_light) < TSM_LIT_COSINE)
                glow += single_scatter_along_view(tsm_slot, sp, s, visibility);
#endif
            t.trans += glow * u_light_weights[i].x;
        }
        return;
    }
#endif
    if (sp.translucent && st.shadowed && d > 0.0)
        t.trans += TRANSLUCENCY_TERM(i, sp, s.to_light, d) * u_light_weights[i].x;
}


LightTotals shade_lights(SurfacePoint sp, vec3 direct_start) {
    LightTotals t = LightTotals(direct_start, vec3(0.0), 0.0, false);
#if LIGHT_COUNT > 0
    shade_light(0, LIGHT0_TYPE, LIGHT0_SHADOWED != 0, LIGHT0_TSM, sp, t);
#endif
#if LIGHT_COUNT > 1
    shade_light(1, LIGHT1_TYPE, LIGHT1_SHADOWED != 0, LIGHT1_TSM, sp, t);
#endif
#if LIGHT_COUNT > 2
    shade_light(2, LIGHT2_TYPE, LIGHT2_SHADOWED != 0, LIGHT2_TSM, sp, t);
#endif
#if LIGHT_COUNT > 3
    shade_light(3, LIGHT3_TYPE, LIGHT3_SHADOWED != 0, LIGHT3_TSM, sp, t);
#endif
#if LIGHT_COUNT > 4
    shade_light(4, LIGHT4_TYPE, LIGHT4_SHADOWED != 0, LIGHT4_TSM, sp, t);
#endif
#if LIGHT_COUNT > 5
    shade_light(5, LIGHT5_TYPE, LIGHT5_SHADOWED != 0, LIGHT5_TSM, sp, t);
#endif
#if LIGHT_COUNT > 6
    shade_light(6, LIGHT6_TYPE, LIGHT6_SHADOWED != 0, LIGHT6_TSM, sp, t);
#endif
#if LIGHT_COUNT > 7
    shade_light(7, LIGHT7_TYPE, LIGHT7_SHADOWED != 0, LIGHT7_TSM, sp, t);
#endif
#if LIGHT_COUNT > 8
#error "LIGHT_COUNT above 8: extend the unrolled loop with MAX_LIGHTS"
#endif
    return t;
}

#endif
