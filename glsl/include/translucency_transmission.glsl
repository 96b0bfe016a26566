// The `transmission` term (the plan's transmission tier): light that crosses the prim
// straight through along the light and leaves where it is seen, with no lateral transport
// and no pass of its own:
//   L_t = (1/π) · E · cosθ · A(cosθ) · T(d) · scale
// E the light's irradiance, cosθ the entry cosine (a slab's and a sphere chord's equal the
// exit cosine max(−n·L, 0)), A the medium's directional albedo at that cosine (the share
// of the entering light that diffuses back out of a half-space), T(d) the share of it a
// slab of thickness d (the light's shadow map) passes to its far face (1-D diffusion:
// medium_slab_transmission). Numpy twins: delegate/shading/medium.py
// (directional_albedo, slab_transmission_factor). ``u_translucency_artistic``: translucencyScale alone.
#ifndef HDJADE_TRANSLUCENCY_TRANSMISSION_GLSL
#define HDJADE_TRANSLUCENCY_TRANSMISSION_GLSL
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/medium.glsl"
#include "include/surface.glsl"
#include "include/translucent_material.glsl"

vec3 translucency_transmission(int i, SurfacePoint sp, vec3 to_light, float d) {
    float cos_in = max(-dot(sp.n, to_light), 0.0);
    LightSample s = light_sample(i, sp.x);
    vec3 albedo = medium_albedo_of(sp.sigma_s, sp.sigma_a);
    vec3 a = medium_directional_albedo(cos_in, albedo);
    vec3 t = medium_slab_transmission(d, sp.sigma_s, sp.sigma_a);
    return s.irradiance * (cos_in * INV_PI) * a * t * u_translucency_artistic;
}

#endif
