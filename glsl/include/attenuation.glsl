// Thickness attenuation d·σ1·exp(−d·σ2) (numpy twin: delegate/shading/attenuation.py).
//
// d: thickness |x_out − x_in| and σ: per-channel coefficients, in the same length unit
// (the caller converts per-mm material values with metersPerUnit). Inputs ≥ 0.
// Modes (σ1 = σ_s always):
//   ATTEN_PAPER     σ2 = σ_a (Banterle & Chalmers literally; unclamped, peaks at 1/σ_a).
//   ATTEN_SIGMA_T   σ2 = σ_t = σ_s + σ_a (exactly single scattering).
//   ATTEN_SIGMA_TR  σ2 = σ_tr = √(3 σ_a σ_t) (best fit to path-traced slabs).
//   ATTEN_DIFFUSION single scattering blended into a slab's diffusion transmittance:
//     T = (1 − w)·α τ e^(−τ) + w·α·sinh(r(τ0 + τb))·cosh(r τb) / sinh(r(τ + 2τb)),
//     τ = σ_t d, w = 1 − e^(−τ)(1 + τ), r = σ_tr/σ_t = √(3(1 − α)) (thick: ∝ e^(−σ_tr d)).
// Modes 1–3 are clamped per channel to ≤ albedo σ_s/σ_t: every photon of the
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
#define ATTEN_DIFFUSION 3

const float MAX_OPTICAL_DEPTH = 3.402823466e38;  // dimensionless: largest float32
// diffusion mode, in optical depths (1/σ_t): dipole source depth, extrapolated boundary
// 2A/3 (A = 1, index-matched), and the r·depth below which sinh(x)/x uses its series
const float DIFFUSION_SOURCE_DEPTH = 1.0;
const float DIFFUSION_EXTRAPOLATION = 2.0 / 3.0;
const float SINH_SERIES_BELOW = 1e-3;
const float MULTIPLE_SERIES_BELOW = 1e-2;  // optical depth: series of 1 − e^(−τ)(1 + τ)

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

// sinh(r·c1)/sinh(r·c2) for 0 ≤ c1 ≤ c2, c2 > 0, r ≥ 0 (→ c1/c2 as r → 0); no overflow
vec3 sinh_ratio(vec3 r, float c1, vec3 c2)
{
    vec3 x1 = r * c1, x2 = r * c2;
    bvec3 small = lessThan(x2, vec3(SINH_SERIES_BELOW));
    vec3 series = c1 / c2 * (1.0 + x1 * x1 / 6.0) / (1.0 + x2 * x2 / 6.0);
    vec3 big = exp(x1 - x2) * (1.0 - exp(-2.0 * x1)) / mix(1.0 - exp(-2.0 * x2), vec3(1.0), small);
    return mix(big, series, small);
}

vec3 diffusion_attenuation(float d, vec3 sigma_s, vec3 sigma_a)
{
    vec3 alb = scattering_albedo(sigma_s, sigma_a);
    vec3 tau = min(d * (sigma_s + sigma_a), vec3(MAX_OPTICAL_DEPTH));
    // r = √(3(1 − α)) from σ_a/σ_t (1 − α cancels in float32 when α → 1)
    vec3 sigma_t = sigma_s + sigma_a;
    bvec3 has_medium = greaterThan(sigma_t, vec3(0.0));
    vec3 r = mix(vec3(sqrt(3.0)), sqrt(3.0 * sigma_a / mix(vec3(1.0), sigma_t, has_medium)),
                 has_medium);
    float tb = DIFFUSION_EXTRAPOLATION;
    vec3 slab = alb * sinh_ratio(r, DIFFUSION_SOURCE_DEPTH + tb, tau + 2.0 * tb) * cosh(r * tb);
    vec3 e = exp(-tau);
    // P(≥ 2 interactions) = 1 − e^(−τ)(1 + τ); its series for small τ (cancellation)
    vec3 multiple = mix(1.0 - e * (1.0 + tau), tau * tau * (0.5 - tau / 3.0),
                        lessThan(tau, vec3(MULTIPLE_SERIES_BELOW)));
    vec3 single = alb * tau * e;
    return min((1.0 - multiple) * single + multiple * slab, alb);
}

vec3 thickness_attenuation(float d, vec3 sigma_s, vec3 sigma_a, int mode)
{
    if (mode == ATTEN_DIFFUSION)
        return diffusion_attenuation(d, sigma_s, sigma_a);
    vec3 depth1 = min(d * sigma_s, vec3(MAX_OPTICAL_DEPTH));
    vec3 value = depth1 * exp(-d * attenuation_sigma2(sigma_s, sigma_a, mode));
    if (mode == ATTEN_PAPER)
        return value;
    return min(value, scattering_albedo(sigma_s, sigma_a));
}

#endif
