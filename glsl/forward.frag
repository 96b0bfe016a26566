#version 430
// Forward shading: direct light (Lambert + GGX, shadow-mapped) plus, for JadeTranslucent
// prims, a per-light translucency term (include/translucency_terms.glsl), all lights in
// one pass (include/light_loop.glsl).
//
// Outputs follow the requested AOVs: colour is always at location 0; LOC_DIRECT,
// LOC_TRANSLUCENCY, LOC_NORMAL and LOC_AUX (defines set by passes/forward.py) place
// the others, and an attachment nobody asked for is neither declared nor written.
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/surface.glsl"
#include "include/textures.glsl"
#include "include/translucent_material.glsl"
#include "include/light_loop.glsl"

in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
in vec2 v_uv;

uniform vec3 u_eye;                 // world camera position (perspective)
uniform vec3 u_view_dir;            // world view direction (orthographic)
uniform bool u_orthographic;
uniform bool u_double_sided;
uniform float u_prim_id;
uniform vec3 u_ambient;             // dome light radiance (uniform), W/(m²·sr)

// UsdPreviewSurface (u_ior and u_has_specular are declared by the included terms)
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

layout(location = 0) out vec4 out_color;         // premultiplied RGBA
#ifdef LOC_DIRECT
layout(location = LOC_DIRECT) out vec4 out_direct;
#endif
#ifdef LOC_TRANSLUCENCY
layout(location = LOC_TRANSLUCENCY) out vec4 out_translucency;
#endif
#ifdef LOC_NORMAL
layout(location = LOC_NORMAL) out vec4 out_normal;
#endif
#ifdef LOC_AUX
layout(location = LOC_AUX) out vec4 out_aux;     // thickness, depth, primId, coverage
#endif

void main() {
    vec3 n = normalize(v_normal);
    vec3 v = u_orthographic ? -u_view_dir : normalize(u_eye - v_world);
    if (u_double_sided && dot(n, v) < 0.0) n = -n;

    vec3 base = u_use_vertex_color ? v_color.rgb : u_diffuse;
    float alpha = u_use_vertex_color ? v_color.a * u_opacity : u_opacity;
    // --- UsdUVTexture inputs (textures.glsl) ---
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
    SurfacePoint sp = SurfacePoint(v_world, n, v, diffuse_albedo, f0, roughness);

    // uniform dome: E = π·L
    LightTotals t = shade_lights(sp, emissive + diffuse_albedo * u_ambient);
    vec3 rgb = t.direct + t.trans;
    out_color = vec4(rgb * alpha, alpha);
    // blended opacity is premultiplied "over": alpha 0 leaves the AOV targets as they are
#ifdef LOC_DIRECT
    out_direct = u_blended ? vec4(0.0) : vec4(t.direct, 1.0);
#endif
#ifdef LOC_TRANSLUCENCY
    out_translucency = u_blended ? vec4(0.0) : vec4(t.trans, 1.0);
#endif
#ifdef LOC_NORMAL
    out_normal = u_blended ? vec4(0.0) : vec4(n, 1.0);
#endif
#ifdef LOC_AUX
    out_aux = u_blended ? vec4(0.0) : vec4(t.thickness, gl_FragCoord.z, u_prim_id, 1.0);
#endif
}
