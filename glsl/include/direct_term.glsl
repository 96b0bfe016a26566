// Direct light of one light at a surface point: Lambert + GGX (UsdPreviewSurface),
// shadow-mapped. Irradiance in W/m²; the result is outgoing radiance.
#ifndef HDJADE_DIRECT_TERM_GLSL
#define HDJADE_DIRECT_TERM_GLSL
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/brdf.glsl"
#include "include/surface.glsl"

// Adds light i's diffuse, then specular, radiance to ``direct`` (in that order, so the
// sum rounds as one expression per light).
void add_direct_term(int i, SurfacePoint sp, LightSample s, float visibility,
                     inout vec3 direct) {
    float cos_l = dot(sp.n, s.to_light);
    if (!(cos_l > 0.0)) return;                       // also skips a NaN (zero normal)
    vec3 e = s.irradiance * (cos_l * visibility);
    direct += sp.diffuse_albedo * INV_PI * e * u_light_weights[i].x;
    if (sp.has_specular)
        direct += ggx_specular(sp.n, sp.v, s.to_light, sp.f0, sp.roughness) * e
                  * u_light_weights[i].y;
}

#endif
