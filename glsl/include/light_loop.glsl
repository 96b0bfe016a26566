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
#include "include/dome.glsl"
#ifdef RSM_ENABLED
#include "include/rsm.glsl"
#endif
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
#ifndef LIGHT0_SOFT
#define LIGHT0_SOFT 0
#endif
#ifndef LIGHT0_RSM
#define LIGHT0_RSM -1
#endif
#ifndef LIGHT1_TSM
#define LIGHT1_TSM -1
#endif
#ifndef LIGHT1_SOFT
#define LIGHT1_SOFT 0
#endif
#ifndef LIGHT1_RSM
#define LIGHT1_RSM -1
#endif
#ifndef LIGHT2_TSM
#define LIGHT2_TSM -1
#endif
#ifndef LIGHT2_SOFT
#define LIGHT2_SOFT 0
#endif
#ifndef LIGHT2_RSM
#define LIGHT2_RSM -1
#endif
#ifndef LIGHT3_TSM
#define LIGHT3_TSM -1
#endif
#ifndef LIGHT3_SOFT
#define LIGHT3_SOFT 0
#endif
#ifndef LIGHT3_RSM
#define LIGHT3_RSM -1
#endif
#ifndef LIGHT4_TSM
#define LIGHT4_TSM -1
#endif
#ifndef LIGHT4_SOFT
#define LIGHT4_SOFT 0
#endif
#ifndef LIGHT4_RSM
#define LIGHT4_RSM -1
#endif
#ifndef LIGHT5_TSM
#define LIGHT5_TSM -1
#endif
#ifndef LIGHT5_SOFT
#define LIGHT5_SOFT 0
#endif
#ifndef LIGHT5_RSM
#define LIGHT5_RSM -1
#endif
#ifndef LIGHT6_TSM
#define LIGHT6_TSM -1
#endif
#ifndef LIGHT6_SOFT
#define LIGHT6_SOFT 0
#endif
#ifndef LIGHT6_RSM
#define LIGHT6_RSM -1
#endif
#ifndef LIGHT7_TSM
#define LIGHT7_TSM -1
#endif
#ifndef LIGHT7_SOFT
#define LIGHT7_SOFT 0
#endif
#ifndef LIGHT7_RSM
#define LIGHT7_RSM -1
#endif
#ifndef LIGHT8_TSM
#define LIGHT8_TSM -1
#endif
#ifndef LIGHT8_SOFT
#define LIGHT8_SOFT 0
#endif
#ifndef LIGHT8_RSM
#define LIGHT8_RSM -1
#endif
#ifndef LIGHT9_TSM
#define LIGHT9_TSM -1
#endif
#ifndef LIGHT9_SOFT
#define LIGHT9_SOFT 0
#endif
#ifndef LIGHT9_RSM
#define LIGHT9_RSM -1
#endif
#ifndef LIGHT10_TSM
#define LIGHT10_TSM -1
#endif
#ifndef LIGHT10_SOFT
#define LIGHT10_SOFT 0
#endif
#ifndef LIGHT10_RSM
#define LIGHT10_RSM -1
#endif
#ifndef LIGHT11_TSM
#define LIGHT11_TSM -1
#endif
#ifndef LIGHT11_SOFT
#define LIGHT11_SOFT 0
#endif
#ifndef LIGHT11_RSM
#define LIGHT11_RSM -1
#endif
#ifndef LIGHT12_TSM
#define LIGHT12_TSM -1
#endif
#ifndef LIGHT12_SOFT
#define LIGHT12_SOFT 0
#endif
#ifndef LIGHT12_RSM
#define LIGHT12_RSM -1
#endif
#ifndef LIGHT13_TSM
#define LIGHT13_TSM -1
#endif
#ifndef LIGHT13_SOFT
#define LIGHT13_SOFT 0
#endif
#ifndef LIGHT13_RSM
#define LIGHT13_RSM -1
#endif
#ifndef LIGHT14_TSM
#define LIGHT14_TSM -1
#endif
#ifndef LIGHT14_SOFT
#define LIGHT14_SOFT 0
#endif
#ifndef LIGHT14_RSM
#define LIGHT14_RSM -1
#endif
#ifndef LIGHT15_TSM
#define LIGHT15_TSM -1
#endif
#ifndef LIGHT15_SOFT
#define LIGHT15_SOFT 0
#endif
#ifndef LIGHT15_RSM
#define LIGHT15_RSM -1
#endif

#ifndef DOME_SAMPLE_COUNT
#define DOME_SAMPLE_COUNT 0
#endif

struct LightTotals {
    vec3 direct;          // outgoing radiance of the direct term
    vec3 trans;           // outgoing radiance of the translucency term
    float thickness;      // d of the first shadowed light (the thickness AOV)
    bool thickness_set;
    vec3 dome_open;       // Σ w·V·keep over the dome's samples (w = E·cos: their weight)
    float dome_weight;    // Σ w
};

// Per light: the thickness always (one shadow tap), the filtered visibility only on faces
// the light reaches (where the direct term uses it). ``tsm_slot`` ≥ 0: the light's glow is
// the translucent shadow map's (include/translucency_tsm.glsl, everywhere on the prim);
// otherwise the selected term, only where light travelled through matter (d > 0: the
// term vanishes at d = 0 in every mode).
// One of the stage's lights (unrolled by shade_lights: its type, shadowed and soft flags
// and its capture slot are constants, so only the code it needs is compiled).
void shade_light(int i, int type, bool shadowed, int tsm_slot, bool soft, int rsm_slot,
                 SurfacePoint sp, inout LightTotals t) {
    LightSample s = light_sample_of_type(i, type, sp.x);
#if defined(RSM_ENABLED) && !defined(TSM_VERTEX_GLOW)
    // the light's bounce off the opaque surfaces (include/rsm.glsl), where any can reach
    // this prim (at the vertices on the vertex route: shade_lights adds it)
    if (rsm_slot >= 0 && sp.receives_bounce)
        t.direct += sp.diffuse_albedo * rsm_irradiance(rsm_slot, sp.x, sp.n)
                    * (INV_PI * u_light_weights[i].x);
#endif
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
        visibility = soft ? shadow_visibility_soft(i, st, sp.x) : shadow_visibility(st);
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
            // how much of this light the surface term receives here: its shadow and its
            // ShapingAPI cone (outside a spot's cone the glow of the lit patch beside it
            // shows, as under a shadow)
            float lit = visibility
                        * light_cone_factor(i, dot(-s.to_light, u_light_axis[i]));
#ifdef TSM_VERTEX_GLOW
            vec3 glow = tsm_at_vertices ? translucency_tsm_vertex(tsm_slot, sp, s.to_light, lit)
                                        : translucency_tsm(tsm_slot, sp, s.to_light, lit,
                                                           tsm_centre);
#else
            vec3 glow = translucency_tsm(tsm_slot, sp, s.to_light, lit, tsm_centre);
#endif
            // single scattering of the light that reached the view ray through matter
            // (unlit points: on lit ones the surface term holds it)
#if TSM_SINGLE_SCATTER
            if (dot(sp.n, s.to_light) < TSM_LIT_COSINE)   // the surface term holds the rest
                glow += tsm_single_scatter(tsm_slot, sp, s.to_light, s.irradiance, lit);
#endif
            t.trans += glow * u_light_weights[i].x;
        }
        return;
    }
#endif
    if (sp.translucent && st.shadowed && d > 0.0)
        t.trans += TRANSLUCENCY_TERM(i, sp, s.to_light, d) * u_light_weights[i].x;
}

#if DOME_SAMPLE_COUNT > 0
// A dome's sample (lighting/dome_samples.py), in a loop the compiler keeps (a uniform
// count): instead of a direct term of its own, its soft shadow (and a thin part's keep)
// weighs the dome's SH term, which shade_lights adds once, E_SH(n)·Σ w·V·keep / Σ w with
// w = E·cos its weight: exact where nothing occludes. Its glow is a directional light's
// (summed at the vertices on the vertex route); no single scattering.
uniform int u_dome_first;                    // the first sample's light index
uniform int u_dome_count;

void shade_dome_sample(int i, SurfacePoint sp, inout LightTotals t) {
    LightSample s = light_sample_of_type(i, LIGHT_DISTANT, sp.x);
    float c = dot(sp.n, s.to_light);
    bool shadowed = u_light_shadow_tile[i] >= 0;
#ifdef TSM_ENABLED
    int slot = u_light_tsm_slot[i];
#endif
    float visibility = 0.0;
    float entered = 0.0;      // the capture's own notion: the point is its first surface
    if (c > 0.0) {
        ShadowTexel st = shadow_texel_of(i, LIGHT_DISTANT, shadowed, sp.x, sp.n, s.to_light);
        visibility = shadow_visibility_soft(i, st, sp.x);
#ifdef TSM_ENABLED
        if (slot >= 0) entered = tsm_entered(slot, sp.x, c);
#endif
        vec3 keep = vec3(1.0);
#ifdef TSM_ENABLED
        if (slot >= 0 && sp.translucent && sp.medium_surface)
            keep = tsm_surface_keep(slot, sp);
#endif
        float w = c * (s.irradiance.r + s.irradiance.g + s.irradiance.b);
        t.dome_open += w * visibility * keep;
        t.dome_weight += w;
    }
#if defined(TSM_ENABLED) && !defined(TSM_VERTEX_GLOW)
    vec3 centre = slot >= 0 ? tsm_walk_centre(slot, sp.x) : vec3(0.0);   // uniform flow
    if (slot >= 0 && sp.translucent)
        t.trans += translucency_tsm_shared(slot, sp, s.to_light, tsm_dome_share(c, entered),
                                           centre) * u_light_weights[i].x;
#endif
}
#endif

LightTotals shade_lights(SurfacePoint sp, vec3 direct_start) {
    LightTotals t = LightTotals(direct_start, vec3(0.0), 0.0, false, vec3(0.0), 0.0);
#if LIGHT_COUNT > 0
    shade_light(0, LIGHT0_TYPE, LIGHT0_SHADOWED != 0, LIGHT0_TSM,
                LIGHT0_SOFT != 0, LIGHT0_RSM, sp, t);
#endif
#if LIGHT_COUNT > 1
    shade_light(1, LIGHT1_TYPE, LIGHT1_SHADOWED != 0, LIGHT1_TSM,
                LIGHT1_SOFT != 0, LIGHT1_RSM, sp, t);
#endif
#if LIGHT_COUNT > 2
    shade_light(2, LIGHT2_TYPE, LIGHT2_SHADOWED != 0, LIGHT2_TSM,
                LIGHT2_SOFT != 0, LIGHT2_RSM, sp, t);
#endif
#if LIGHT_COUNT > 3
    shade_light(3, LIGHT3_TYPE, LIGHT3_SHADOWED != 0, LIGHT3_TSM,
                LIGHT3_SOFT != 0, LIGHT3_RSM, sp, t);
#endif
#if LIGHT_COUNT > 4
    shade_light(4, LIGHT4_TYPE, LIGHT4_SHADOWED != 0, LIGHT4_TSM,
                LIGHT4_SOFT != 0, LIGHT4_RSM, sp, t);
#endif
#if LIGHT_COUNT > 5
    shade_light(5, LIGHT5_TYPE, LIGHT5_SHADOWED != 0, LIGHT5_TSM,
                LIGHT5_SOFT != 0, LIGHT5_RSM, sp, t);
#endif
#if LIGHT_COUNT > 6
    shade_light(6, LIGHT6_TYPE, LIGHT6_SHADOWED != 0, LIGHT6_TSM,
                LIGHT6_SOFT != 0, LIGHT6_RSM, sp, t);
#endif
#if LIGHT_COUNT > 7
    shade_light(7, LIGHT7_TYPE, LIGHT7_SHADOWED != 0, LIGHT7_TSM,
                LIGHT7_SOFT != 0, LIGHT7_RSM, sp, t);
#endif
#if LIGHT_COUNT > 8
    shade_light(8, LIGHT8_TYPE, LIGHT8_SHADOWED != 0, LIGHT8_TSM,
                LIGHT8_SOFT != 0, LIGHT8_RSM, sp, t);
#endif
#if LIGHT_COUNT > 9
    shade_light(9, LIGHT9_TYPE, LIGHT9_SHADOWED != 0, LIGHT9_TSM,
                LIGHT9_SOFT != 0, LIGHT9_RSM, sp, t);
#endif
#if LIGHT_COUNT > 10
    shade_light(10, LIGHT10_TYPE, LIGHT10_SHADOWED != 0, LIGHT10_TSM,
                LIGHT10_SOFT != 0, LIGHT10_RSM, sp, t);
#endif
#if LIGHT_COUNT > 11
    shade_light(11, LIGHT11_TYPE, LIGHT11_SHADOWED != 0, LIGHT11_TSM,
                LIGHT11_SOFT != 0, LIGHT11_RSM, sp, t);
#endif
#if LIGHT_COUNT > 12
    shade_light(12, LIGHT12_TYPE, LIGHT12_SHADOWED != 0, LIGHT12_TSM,
                LIGHT12_SOFT != 0, LIGHT12_RSM, sp, t);
#endif
#if LIGHT_COUNT > 13
    shade_light(13, LIGHT13_TYPE, LIGHT13_SHADOWED != 0, LIGHT13_TSM,
                LIGHT13_SOFT != 0, LIGHT13_RSM, sp, t);
#endif
#if LIGHT_COUNT > 14
    shade_light(14, LIGHT14_TYPE, LIGHT14_SHADOWED != 0, LIGHT14_TSM,
                LIGHT14_SOFT != 0, LIGHT14_RSM, sp, t);
#endif
#if LIGHT_COUNT > 15
    shade_light(15, LIGHT15_TYPE, LIGHT15_SHADOWED != 0, LIGHT15_TSM,
                LIGHT15_SOFT != 0, LIGHT15_RSM, sp, t);
#endif
#if LIGHT_COUNT > 16
#error "LIGHT_COUNT above 16: extend the unrolled loop with MAX_LIGHTS"
#endif
#ifdef TSM_VERTEX_GLOW
    if (sp.translucent)
        t.trans += translucency_tsm_vertex_once(sp);
#ifdef RSM_ENABLED
    t.direct += sp.diffuse_albedo * v_tsm_rsm * INV_PI;
#endif
#endif
#if DOME_SAMPLE_COUNT > 0
    for (int k = 0; k < u_dome_count; ++k)
        shade_dome_sample(u_dome_first + k, sp, t);
    // the domes' SH term, occluded by what their samples' shadows hide
    vec3 open = t.dome_weight > 0.0 ? t.dome_open / t.dome_weight : vec3(1.0);
    t.direct += sp.diffuse_albedo * dome_irradiance(sp.n) * open * INV_PI;
#endif
    return t;
}

#endif
