// Thickness attenuation d·σ1·exp(−d·σ2) (numpy twin: delegate/shading/attenuation.py).
//
// d: thickness |x_out − x_in| and σ: per-channel coefficients, in the same length unit
// (the caller converts per-mm material values with metersPerUnit). Inputs ≥ 0.
// Modes (σ1 = σ_s always):
//   ATTEN_PAPER     σ2 = σ_a (Banterle & Chalmers literally; unclamped, peaks at 1/σ_a).
//   ATTEN_SIGMA_T   σ2 = σ_t = σ_s + σ_a (exactly single scattering).
//   ATTEN_SIGMA_TR  σ2 = σ_tr = √(3 σ_a σ_t) (best fit to path-traced slabs).
// Modes 1 and 2 are clamped per channel to ≤ albedo σ_s/σ_t: every photon of the
// scattered term interacted at least once and each interaction keeps only σ_s/σ_t of its
// energy, so a slab never re-emits more than albedo × what it receives (sigma_tr with
// σ_a → 0 would otherwise grow like d·σ_s). σ_t = 0 gives albedo 0.
// Finite for d ∈ [0, 1e6], σ ∈ [0, 1e4]: d·σ1 is capped at the largest float so the
// product with exp(−d·σ2) = 0 is never inf·0.
#ifndef HDJADE_ATTENUATION_GLSL
#define HDJADE_ATTENUATION_GLSL

#define ATTEN_PAPER 0
#define ATTEN_SIGMA_T 1
#define ATTEN_SIGMA_TR 2

const float MAX_OPTICAL_DEPTH = 3.402823466e38;  // dimensionless: largest float32

vec3 attenuation_sigma2(vec3 sigma_s, vec3 sigma_a, int mode)
{
    vec3 sigma_t = sigma_s + sigma_a;
    if (mode == ATTEN_PAPER)
        return sigma_a;
    if (mode == ATTEN_SIGMA_T)
        return sigma_t;
    return sqrt(3.0 * sigma_a * sigma_t);
}

vec3 scattering_albedo(vec3 sigma_s, vec3 sigma_a)
{
    vec3 sigma_t = sigma_s + sigma_a;
    bvec3 has_medium = greaterThan(sigma_t, vec3(0.0));
    return mix(vec3(0.0), sigma_s / mix(vec3(1.0), sigma_t, has_medium), has_medium);
}

vec3 thickness_attenuation(float d, vec3 sigma_s, vec3 sigma_a, int mode)
{
    vec3 depth1 = min(d * sigma_s, vec3(MAX_OPTICAL_DEPTH));
    vec3 value = depth1 * exp(-d * attenuation_sigma2(sigma_s, sigma_a, mode));
    if (mode == ATTEN_PAPER)
        return value;
    return min(value, scattering_albedo(sigma_s, sigma_a));
}

#endif
