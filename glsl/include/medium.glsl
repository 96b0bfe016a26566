// The surface term of a translucent medium (numpy twin: delegate/shading/medium.py).
//
// Reflectance of a semi-infinite, index-matched, isotropically scattering medium, all
// orders (Chandrasekhar 1950): f(μ_i, μ_o) = ϖ/(4π) · H(μ_i) H(μ_o)/(μ_i + μ_o), per channel,
// with H from Hapke's closed form (Hapke 2002, eq. 13; < 1% from the exact H for ϖ ≤ 0.999).
// ϖ = σ_s/(σ_s + σ_a). medium_slab_factor: the share of that reflectance a finite chord
// along the light keeps (1-D diffusion between extrapolated boundaries).
#ifndef HDJADE_MEDIUM_GLSL
#define HDJADE_MEDIUM_GLSL
#include "include/common.glsl"

const float MEDIUM_MIN_COSINE = 1e-3;
const float MEDIUM_MAX_ALBEDO = 1.0 - 1e-7;
const float MEDIUM_EXTRAPOLATION = 2.0 / 3.0;   // z_b·σ_t (index-matched: A = 1)
const float MEDIUM_SOURCE_DEPTH = 1.0;          // z_r·σ_t

vec3 medium_albedo_of(vec3 sigma_s, vec3 sigma_a) {
    vec3 t = sigma_s + sigma_a;
    vec3 a = sigma_s / max(t, vec3(1e-30));
    return clamp(mix(vec3(0.0), a, greaterThan(t, vec3(0.0))), 0.0, MEDIUM_MAX_ALBEDO);
}

vec3 medium_h(float mu, vec3 albedo) {
    mu = max(mu, MEDIUM_MIN_COSINE);
    vec3 g = sqrt(1.0 - albedo);
    vec3 r0 = (1.0 - g) / (1.0 + g);
    return 1.0 / (1.0 - albedo * mu * (r0 + 0.5 * (1.0 - 2.0 * r0 * mu) * log((1.0 + mu) / mu)));
}

// fraction of a collimated beam at μ the half-space reflects: 1 − H(μ)·√(1−ϖ)
vec3 medium_directional_albedo(float mu, vec3 albedo) {
    return 1.0 - medium_h(max(mu, 0.0), albedo) * sqrt(1.0 - albedo);
}

// f in 1/sr (times E·cos θ_i gives radiance)
vec3 medium_brdf(float cos_in, float cos_out, vec3 albedo) {
    float mi = max(cos_in, MEDIUM_MIN_COSINE), mo = max(cos_out, MEDIUM_MIN_COSINE);
    return albedo * (0.25 * INV_PI) * medium_h(mi, albedo) * medium_h(mo, albedo) / (mi + mo);
}

// share of the semi-infinite reflectance a slab of thickness ``chord`` keeps (σ in 1/unit
// of chord): the interacting share 1 − e^(−σ_t·chord) times the diffusion's split towards
// the lit face (source min(z_r, chord/2) deep); 1 for chord → ∞
// the slab factors' terms: σ_t, σ_tr, the chord, the source's depth z′ = min(z_r,
// chord/2) + z_b and the length L = chord + 2z_b between the extrapolated boundaries
struct MediumSlab {
    vec3 t, tr, zp, len;
    float c;
};

MediumSlab medium_slab(float chord, vec3 sigma_s, vec3 sigma_a) {
    MediumSlab m;
    m.t = max(sigma_s + sigma_a, vec3(1e-12));
    m.tr = sqrt(3.0 * sigma_a * m.t);
    m.c = max(chord, 0.0);
    m.zp = min(MEDIUM_SOURCE_DEPTH / m.t, vec3(0.5 * m.c)) + MEDIUM_EXTRAPOLATION / m.t;
    m.len = m.c + 2.0 * MEDIUM_EXTRAPOLATION / m.t;
    return m;
}

vec3 medium_slab_factor(float chord, vec3 sigma_s, vec3 sigma_a) {
    MediumSlab m = medium_slab(chord, sigma_s, sigma_a);
    vec3 t = m.t, tr = m.tr, zp = m.zp, len = m.len;
    float c = m.c;
    vec3 x = max(len - zp, vec3(0.0));
    vec3 num = 1.0 - exp(-2.0 * tr * x);
    vec3 den = 1.0 - exp(-2.0 * tr * len);
    vec3 ratio = exp(tr * (x - len + zp)) * num / max(den, vec3(1e-30));
    vec3 split = mix(ratio, x / max(len, vec3(1e-30)), lessThan(tr * len, vec3(1e-4)));
    return clamp((1.0 - exp(-t * c)) * split, 0.0, 1.0);
}

// share of the semi-infinite reflectance the same slab passes to its far face (same 1-D
// diffusion: [sinh(σ_tr z′)/sinh(σ_tr L)] / e^(−σ_tr z′)); with medium_slab_factor it sums
// to the interacting share where nothing is absorbed; 0 for chord → ∞
vec3 medium_slab_transmission(float chord, vec3 sigma_s, vec3 sigma_a) {
    MediumSlab m = medium_slab(chord, sigma_s, sigma_a);
    vec3 t = m.t, tr = m.tr, zp = m.zp, len = m.len;
    float c = m.c;
    vec3 num = 1.0 - exp(-2.0 * tr * zp);
    vec3 den = 1.0 - exp(-2.0 * tr * len);
    vec3 ratio = exp(tr * (2.0 * zp - len)) * num / max(den, vec3(1e-30));
    vec3 split = mix(ratio, zp / max(len, vec3(1e-30)), lessThan(tr * len, vec3(1e-4)));
    return clamp((1.0 - exp(-t * c)) * split, 0.0, 1.0);
}

#endif
