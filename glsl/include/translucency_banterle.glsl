// Banterle & Chalmers' translucency of one light (SCCG 2006), the `banterle` term:
//   L_t = (1/π) · E_SH(R) · d·σ1·exp(−d·σ2) · scale
// E_SH the SH irradiance of the prim's accumulation cube along the refracted light
// vector R, d the thickness from the light's shadow map (world units), σ in 1/world unit.
// Numpy twins: delegate/shading/sh.py, optics.py, attenuation.py.
#ifndef HDJADE_TRANSLUCENCY_BANTERLE_GLSL
#define HDJADE_TRANSLUCENCY_BANTERLE_GLSL
#include "include/common.glsl"
#include "include/sh.glsl"
#include "include/optics.glsl"
#include "include/attenuation.glsl"
#include "include/surface.glsl"
#include "include/translucent_material.glsl"

// SH coefficients, light-major from each prim's sp.sh_base: vec4 sh_coeffs[base + light·9
// + k] (rgb). A uniform block: the forward pass binds the drawn prim's (base 0), the
// deferred pass every translucent prim's in one block. SH_BLOCK_VEC4S sizes it.
layout(std140, binding = UBO_SH_COEFFICIENTS) uniform ShCoefficients {
    vec4 sh_coeffs[SH_BLOCK_VEC4S];
};

vec3 translucency_banterle(int i, SurfacePoint sp, vec3 to_light, float d) {
    vec3 L[9];
    for (int k = 0; k < 9; ++k) L[k] = sh_coeffs[sp.sh_base + i * 9 + k].rgb;
    vec3 R = refract_light(to_light, sp.n, sp.ior, REFRACTION_MODE);
    vec3 E = sh_irradiance(L, R);
    vec3 T = thickness_attenuation(d, sp.sigma_s, sp.sigma_a, ATTENUATION_MODE);
    // a sphere's chord and a slab meet both surfaces at the same angle, so the exit
    // cosine stands in for the entry irradiance's cosine (no normal in the shadow map)
    float entry_cos = bool(EXIT_COSINE) ? max(-dot(sp.n, to_light), 0.0) : 1.0;
    return E * T * (INV_PI * u_translucency_scale * entry_cos);
}

#endif
