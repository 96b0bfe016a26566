// The drawn prim's surface at this fragment (UsdPreviewSurface + UsdUVTexture inputs +
// JadeTranslucent), shared by the forward pass and the deferred G-buffer pass.
#ifndef HDJADE_SURFACE_EVAL_GLSL
#define HDJADE_SURFACE_EVAL_GLSL
#include "include/dome.glsl"
#include "include/surface.glsl"
#include "include/textures.glsl"
#include "include/translucent_material.glsl"

in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
in vec2 v_uv;

uniform vec3 u_eye;                 // world camera position (perspective)
uniform vec3 u_view_dir;            // world view direction (orthographic)
uniform bool u_orthographic;
uniform bool u_double_sided;
uniform float u_prim_id;
uniform float u_mean_chord;         // the prim's 4V/S (world units; ≤ 0: none), include/dome.glsl

// UsdPreviewSurface (u_ior is JadeTranslucent's too: translucent_material.glsl)
uniform bool u_use_vertex_color;    // unbound: displayColor drives diffuse
uniform vec3 u_diffuse;
uniform vec3 u_emissive;
uniform vec3 u_specular;
uniform bool u_specular_workflow;
uniform float u_metallic;
uniform float u_roughness;
uniform float u_opacity;
uniform float u_opacity_threshold;  // > 0: masked (discard below, opaque above)
uniform bool u_blended;             // blended opacity: only the colour target accumulates
uniform bool u_has_specular;        // false for the unbound fallback and translucent prims
uniform bool u_medium_surface;      // JadeTranslucent with colorSource = medium

vec3 view_direction(vec3 x) {
    return u_orthographic ? -u_view_dir : normalize(u_eye - x);
}

// Evaluates the surface; ``alpha`` its coverage, ``direct_start`` the light-independent
// outgoing radiance (emission + the domes: include/dome.glsl). Discards masked-out texels.
SurfacePoint evaluate_surface(out float alpha, out vec3 direct_start) {
    vec3 n = normalize(v_normal);
    vec3 v = view_direction(v_world);
    if (u_double_sided && dot(n, v) < 0.0) n = -n;

    vec3 base = u_use_vertex_color ? v_color.rgb : u_diffuse;
    alpha = u_use_vertex_color ? v_color.a * u_opacity : u_opacity;
    vec3 emissive = u_emissive;
    float roughness = u_roughness, metallic = u_metallic;
    if (u_tex_on[SLOT_DIFFUSE]) base = sample_slot(SLOT_DIFFUSE, v_uv).rgb;
    if (u_tex_on[SLOT_EMISSIVE]) emissive = sample_slot(SLOT_EMISSIVE, v_uv).rgb;
    if (u_tex_on[SLOT_ROUGHNESS]) roughness = sample_slot_scalar(SLOT_ROUGHNESS, v_uv);
    if (u_tex_on[SLOT_METALLIC]) metallic = sample_slot_scalar(SLOT_METALLIC, v_uv);
    if (u_tex_on[SLOT_OPACITY]) alpha = sample_slot_scalar(SLOT_OPACITY, v_uv);
    if (u_tex_on[SLOT_NORMAL])
        n = perturb_normal(n, v_world, v_uv, normalize(sample_slot(SLOT_NORMAL, v_uv).xyz));
    if (u_opacity_threshold > 0.0) {
        if (alpha < u_opacity_threshold) discard;
        alpha = 1.0;
    }
    vec3 f0 = u_specular_workflow ? u_specular
            : mix(vec3(pow((u_ior - 1.0) / (u_ior + 1.0), 2.0)), base, metallic);
    vec3 diffuse_albedo = u_specular_workflow ? base : base * (1.0 - metallic);
#if defined(DOME_SAMPLE_COUNT) && DOME_SAMPLE_COUNT > 0
    direct_start = emissive;          // the light loop adds the dome, occluded
#else
    direct_start = emissive + dome_radiance_out(n, diffuse_albedo, u_medium_surface,
                                                u_mean_chord, u_sigma_s, u_sigma_a);
#endif
    return SurfacePoint(v_world, n, v, diffuse_albedo, f0, roughness, u_has_specular,
                        u_translucent, u_medium_surface, u_sigma_s, u_sigma_a, u_ior, 0,
                        u_self_view, u_receives_bounce);
}

#endif
