// DomeLight terms (numpy twins: delegate/shading/dome.py, medium.py).
//
// Ambient: the domes' radiance as 9 SH coefficients in world space (u_ambient_sh, from
// the lat-long image or the uniform colour), irradiance E(n) by Ramamoorthi & Hanrahan.
// A Lambert surface returns albedo·E(n)/π. A medium surface (JadeTranslucent, colour from
// the medium) of mean chord c̄ — Cauchy's 4V/S, the mean length of the lines of an
// isotropic field through a convex body, which is what a dome sends through a prim —
// keeps the slab's share R(c̄) of its reflectance and adds the light the far side takes in
// and passes through, T(c̄)·E(−n): albedo·[R(c̄)·E(n) + T(c̄)·E(−n)]/π. Where nothing is
// absorbed R + T is the interacting share, so a white sphere in a white dome reads the
// dome. c̄ ≤ 0 (open surfaces, unknown volume) takes the semi-infinite medium (R = 1, T = 0).
//
// Background: the dome's radiance along a view direction through its lat-long image
// (OpenEXR mapping: u = (π − atan2(x, z))/2π, v = (π/2 − asin y)/π in the dome's frame).
#ifndef HDJADE_DOME_GLSL
#define HDJADE_DOME_GLSL
#include "include/common.glsl"
#include "include/sh.glsl"
#include "include/medium.glsl"

uniform vec3 u_ambient_sh[SH_COEFFICIENT_COUNT];   // radiance SH, W/(m²·sr)·sr

vec3 dome_irradiance(vec3 n) {
    return sh_irradiance(u_ambient_sh, n);
}

// outgoing radiance of the dome-lit surface at normal n (see above)
vec3 dome_radiance_out(vec3 n, vec3 albedo, bool medium, float mean_chord, vec3 sigma_s,
                       vec3 sigma_a) {
    vec3 front = dome_irradiance(n);
    if (!medium || !(mean_chord > 0.0))
        return albedo * front * INV_PI;
    vec3 keep = medium_slab_factor(mean_chord, sigma_s, sigma_a);
    vec3 pass = medium_slab_transmission(mean_chord, sigma_s, sigma_a);
    return albedo * (keep * front + pass * dome_irradiance(-n)) * INV_PI;
}

vec2 dome_latlong_uv(vec3 d) {
    float phi = atan(d.x, d.z);
    float theta = asin(clamp(d.y, -1.0, 1.0));
    return vec2(fract((PI - phi) * (0.5 * INV_PI)), (0.5 * PI - theta) * INV_PI);
}

#endif
