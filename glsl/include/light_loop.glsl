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
#ifdef TSM_VERTEX_GLOW
    bool tsm_at_vertices = tsm_slot >= 0 && tsm_slot < TSM_VERTEX_GLOW;   // a constant: the
                                             // walk is compiled out
#else
    bool tsm_at_vertices = false;
#endif
    if (tsm_slot >= 0 && !tsm_at_vertices)   // a constant: uniform control flow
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
#ifdef TSM_VERTEX_GLOW
            vec3 glow = tsm_at_vertices ? translucency_tsm_vertex(tsm_slot, sp, s.to_light,
                                                                  visibility)
                                        : translucency_tsm(tsm_slot, sp, s.to_light, visibility,
                                                           tsm_centre);
#else
            vec3 glow = translucency_tsm(tsm_slot, sp, s.to_light, visibility, tsm_centre);
#endif
            // single scattering of the light that reached the view ray through matter
            // (unlit points: on lit ones the surface term holds it)
#if TSM_SINGLE_SCATTER
            if (dot(sp.n, s.to_light) < TSM_LIT_COSINE)   // the surface term holds the rest
                glow += tsm_single_scatter(tsm_slot, sp, s.to_light, s.irradiance, visibility);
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
