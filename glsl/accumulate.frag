#version 430
// What a cube texel stores: the irradiance transmitted *into* the medium at the
// outermost surface point seen from x_a, from one light: (1 − F(θ_i))·E·cos θ_i·V
// (W/m²), F the exact dielectric Fresnel reflectance at the material's ior, V the
// shadow-map visibility. The SH pass projects it as a radiance-like field over the
// directions from x_a; the forward pass reads its cosine-weighted irradiance along R.
#include "include/lights.glsl"
#include "include/optics.glsl"

in vec3 v_world;
in vec3 v_normal;
flat in int v_band;

uniform float u_ior;
layout(location = 0) out vec4 out_transmitted;

void main() {
    vec3 n = normalize(v_normal);
    LightSample s = light_sample(v_band, v_world);
    float cos_i = dot(n, s.to_light);
    if (cos_i <= 0.0) { out_transmitted = vec4(0.0, 0.0, 0.0, 1.0); return; }
    float vis = shadow_lookup(v_band, v_world, n, s.to_light).x;
    float transmit = 1.0 - fresnel_dielectric(cos_i, u_ior);
    out_transmitted = vec4(s.irradiance * (transmit * cos_i * vis), 1.0);
}
