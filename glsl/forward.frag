#version 430
// Forward shading: direct light (Lambert + GGX, shadow-mapped) plus, for JadeTranslucent
// prims, Banterle & Chalmers' translucency per light:
//   L_t = (1/π) · E_SH(R) · d·σ1·exp(−d·σ2) · scale
// E_SH the SH irradiance of the prim's accumulation cube along the refracted light
// vector R, d the thickness from the light's shadow map (world units), σ in 1/world unit.
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/brdf.glsl"
#include "include/sh.glsl"
#include "include/optics.glsl"
#include "include/attenuation.glsl"
#include "include/textures.glsl"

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

// UsdPreviewSurface
uniform bool u_use_vertex_color;    // unbound: displayColor drives diffuse
uniform vec3 u_diffuse;
uniform vec3 u_emissive;
uniform vec3 u_specular;
uniform bool u_specular_workflow;
uniform float u_metallic;
uniform float u_roughness;
uniform float u_opacity;
uniform float u_ior;
uniform bool u_has_specular;        // false for the unbound fallback (pure Lambert)
uniform float u_opacity_threshold;  // > 0: masked (discard below, opaque above)
uniform bool u_blended;             // blended opacity: only the colour target accumulates

// JadeTranslucent
uniform bool u_translucent;
uniform vec3 u_sigma_s;             // 1/world unit
uniform vec3 u_sigma_a;             // 1/world unit
uniform int u_attenuation_mode;
uniform int u_refraction_mode;
uniform float u_translucency_scale;
uniform bool u_exit_cosine;         // weight by max(−n·L, 0): the entry cosine of a chord
layout(std430, binding = 1) readonly buffer ShCoefficients { vec4 sh_coeffs[]; };  // L×9

layout(location = 0) out vec4 out_color;         // premultiplied RGBA
layout(location = 1) out vec4 out_direct;
layout(location = 2) out vec4 out_translucency;
layout(location = 3) out vec4 out_normal;
layout(location = 4) out vec4 out_aux;           // thickness, depth, primId, coverage

vec3 translucency_from(int i, vec3 n, vec3 to_light, float d) {
    vec3 L[9];
    for (int k = 0; k < 9; ++k) L[k] = sh_coeffs[i * 9 + k].rgb;
    vec3 R = refract_light(to_light, n, u_ior, u_refraction_mode);
    vec3 E = sh_irradiance(L, R);
    vec3 T = thickness_attenuation(d, u_sigma_s, u_sigma_a, u_attenuation_mode);
    // a sphere's chord and a slab meet both surfaces at the same angle, so the exit
    // cosine stands in for the entry irradiance's cosine (no normal in the shadow map)
    float entry_cos = u_exit_cosine ? max(-dot(n, to_light), 0.0) : 1.0;
    return E * T * (INV_PI * u_translucency_scale * entry_cos);
}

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

    vec3 direct = emissive + diffuse_albedo * u_ambient;   // uniform dome: E = π·L
    vec3 trans = vec3(0.0);
    float thickness = 0.0;
    bool thickness_set = false;
    for (int i = 0; i < u_light_count; ++i) {
        LightSample s = light_sample(i, v_world);
        vec2 vis_d = shadow_lookup(i, v_world, n, s.to_light);
        if (u_light_shadow_tile[i] >= 0 && !thickness_set) {
            thickness = vis_d.y;
            thickness_set = true;
        }
        float cos_l = dot(n, s.to_light);
        if (cos_l > 0.0) {
            vec3 e = s.irradiance * (cos_l * vis_d.x);
            direct += diffuse_albedo * INV_PI * e * u_light_weights[i].x;
            if (u_has_specular)
                direct += ggx_specular(n, v, s.to_light, f0, roughness) * e
                          * u_light_weights[i].y;
        }
        if (u_translucent && u_light_shadow_tile[i] >= 0)
            trans += translucency_from(i, n, s.to_light, vis_d.y) * u_light_weights[i].x;
    }
    vec3 rgb = direct + trans;
    out_color = vec4(rgb * alpha, alpha);
    out_direct = vec4(direct, 1.0);
    out_translucency = vec4(trans, 1.0);
    out_normal = vec4(n, 1.0);
    out_aux = vec4(thickness, gl_FragCoord.z, u_prim_id, 1.0);
    if (u_blended) {   // premultiplied "over" blending: alpha 0 leaves the AOV targets as is
        out_direct = out_translucency = out_normal = out_aux = vec4(0.0);
    }
}
