#version 430
// Translucent shadow map capture (include/translucency_tsm.glsl): the translucent prims
// seen from one light — orthographic along a directional light, perspective from a local
// one (TSM_PERSPECTIVE). Front faces (depth-tested) write the flux entering the texel and
// its entry position; the back-face draw (TSM_BACK_FACES) writes the metric of the nearest
// back face, from which the gather reads the chord. The metric: the distance along the
// light (directional) or from it (local), ``tsm_origin_metric``.
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/medium.glsl"
#include "include/tsm_origin.glsl"

#ifndef TSM_LIGHT_TYPE
#define TSM_LIGHT_TYPE LIGHT_DISTANT
#endif
#ifndef TSM_PERSPECTIVE
#define TSM_PERSPECTIVE 0
#endif
uniform mat4 u_clip_from_world;     // the capture's view (forward.vert's)
uniform float u_tan_half;           // local: tan of the half field of the capture
in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
in vec2 v_uv;

uniform int u_light;                // the light's index in the frame's layout
uniform vec4 u_origin;              // (to-light, 0) directional; (position, 1) local
uniform vec3 u_texel_flux;          // directional: E · texel area (irradiance × world units²)
uniform float u_texel_tan;          // local: a texel's side on the image plane at distance 1
uniform float u_capture_bias;       // world units added to the shadow test's bias
uniform vec3 u_sigma_s;             // the drawn prim's σ_s′ and σ_a (1/world unit)
uniform vec3 u_sigma_a;
layout(binding = UNIT_TSM_BACK_INPUT) uniform sampler2D u_back_metric;    // the back-face draw's result (drawn first)

#ifdef TSM_BACK_FACES
layout(location = 0) out vec4 out_back;      // metric of the nearest back face
void main() {
    out_back = vec4(tsm_origin_metric(u_origin, v_world), 0.0, 0.0, 1.0);
}
#else
layout(location = 0) out vec4 out_flux;      // Φ rgb, entry metric
layout(location = 1) out vec4 out_position;  // w·x, w
layout(location = 2) out vec4 out_reflected; // power the entry reflects (rgb), -
layout(location = 3) out vec4 out_normal;    // w·n, -
// The flux a texel passes at x (irradiance at normal incidence × the texel's area across
// the ray there): directional, E·texel²; local, E(x)·r²·Ω with Ω = s²/(1 + u² + v²)^(3/2)
// the texel's solid angle (s = u_texel_tan; u, v its image-plane position).
vec3 texel_flux(LightSample ls, vec3 x) {
#if TSM_PERSPECTIVE
    vec3 d = x - u_origin.xyz;
    vec4 clip = u_clip_from_world * vec4(x, 1.0);
    vec2 uv = clip.xy / clip.w * u_tan_half;
    float q = 1.0 + dot(uv, uv);
    return ls.irradiance * (dot(d, d) * u_texel_tan * u_texel_tan / (q * sqrt(q)));
#else
    return u_texel_flux;
#endif
}

void main() {
    vec3 n = normalize(v_normal);
    float visibility = 1.0;
    LightSample ls = light_sample_of_type(u_light, TSM_LIGHT_TYPE, v_world);
    vec3 to_light = ls.to_light;
#if TSM_SHADOWED
    // other casters between the light and the entry (the prim's own first surface is
    // the depth-tested one drawn here)
    ShadowTexel st = shadow_texel_of(u_light, TSM_LIGHT_TYPE, true, v_world, n, to_light);
    st.bias += u_capture_bias;
    visibility = shadow_visibility(st);
#endif
    // only the light that interacts before it leaves again feeds the diffusion: a chord
    // of optical depth τ stops 1 − e^(−τ) of it (the rest passes straight through)
    float back = texelFetch(u_back_metric, ivec2(gl_FragCoord.xy), 0).r;
    float entry = tsm_origin_metric(u_origin, v_world);
    float chord = max(back - entry, 0.0);
    vec3 sigma_t = u_sigma_s + u_sigma_a;
    vec3 interacting = back > NO_BACK_FACE_TEST ? 1.0 - exp(-sigma_t * chord) : vec3(1.0);
    vec3 lit = texel_flux(ls, v_world) * visibility;
    vec3 phi = lit * interacting;
    // what the surface term sends back out (the medium's directional albedo, kept by a
    // thin part): the emitters of the one-bounce interreflection
    vec3 albedo = medium_albedo_of(u_sigma_s, u_sigma_a);
    float mu0 = clamp(dot(n, to_light), 0.0, 1.0);
    vec3 keep = back > NO_BACK_FACE_TEST ? medium_slab_factor(chord, u_sigma_s, u_sigma_a) : vec3(1.0);
    vec3 reflected = lit * medium_directional_albedo(mu0, albedo) * keep;
    float w = (phi.r + phi.g + phi.b) / 3.0;
    out_flux = vec4(phi, entry);
    out_position = vec4(v_world * w, w);
    out_reflected = vec4(reflected, 0.0);
    out_normal = vec4(n * w, 0.0);
}
#endif
