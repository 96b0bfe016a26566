// Direct light of one light at a surface point: Lambert + GGX (UsdPreviewSurface), or for
// a translucent medium whose colour follows its coefficients the medium's own reflectance
// (include/medium.glsl), shadow-mapped. Irradiance in W/m²; the result is outgoing radiance.
#ifndef HDJADE_DIRECT_TERM_GLSL
#define HDJADE_DIRECT_TERM_GLSL
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/brdf.glsl"
#include "include/surface.glsl"
#include "include/medium.glsl"

// Adds light i's diffuse, then specular, radiance to ``direct`` (in that order, so the
// sum rounds as one expression per light).
// ``keep``: the share of a medium's reflectance a thin part keeps (1 elsewhere).
void add_direct_term(int i, SurfacePoint sp, LightSample s, float visibility, vec3 keep,
                     inout vec3 direct) {
    float cos_l = dot(sp.n, s.to_light);
    if (!(cos_l > 0.0)) return;                       // also skips a NaN (zero normal)
    vec3 e = s.irradiance * (cos_l * visibility);
    if (sp.medium_surface)
        direct += medium_brdf(cos_l, dot(sp.n, sp.v), medium_albedo_of(sp.sigma_s, sp.sigma_a))
                  * keep * e * u_light_weights[i].x;
    else
        direct += sp.diffuse_albedo * INV_PI * e * u_light_weights[i].x;
    if (sp.has_specular)
        direct += ggx_specular(sp.n, sp.v, s.to_light, sp.f0, sp.roughness) * e
                  * u_light_weights[i].y;
}

#endif
