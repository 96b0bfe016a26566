// UsdPreviewSurface's BRDF as rasterized: Lambert diffuse + GGX (Trowbridge-Reitz)
// specular with Smith height-correlated visibility and Schlick Fresnel.
#ifndef HDJADE_BRDF_GLSL
#define HDJADE_BRDF_GLSL
#include "include/common.glsl"

// Roughness floor: alpha = roughness² below this makes the GGX lobe a sub-texel spike.
const float MIN_ROUGHNESS = 0.02;

vec3 fresnel_schlick_rgb(vec3 f0, float cos_t) {
    float m = 1.0 - clamp(cos_t, 0.0, 1.0);
    float m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// Specular BRDF value times cos θ_l is *not* included: returns f_s only.
vec3 ggx_specular(vec3 n, vec3 v, vec3 l, vec3 f0, float roughness) {
    vec3 h = normalize(v + l);
    float a = max(roughness, MIN_ROUGHNESS);
    a *= a;
    float a2 = a * a;
    float nh = max(dot(n, h), 0.0);
    float nv = max(dot(n, v), 1e-4);
    float nl = max(dot(n, l), 1e-4);
    float dd = nh * nh * (a2 - 1.0) + 1.0;
    float D = a2 / (PI * dd * dd);
    float gv = nl * sqrt(nv * nv * (1.0 - a2) + a2);
    float gl = nv * sqrt(nl * nl * (1.0 - a2) + a2);
    float Vis = 0.5 / max(gv + gl, 1e-8);
    return D * Vis * fresnel_schlick_rgb(f0, dot(v, h));
}

#endif
