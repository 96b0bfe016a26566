// Refraction of the light direction and dielectric Fresnel terms (numpy twin:
// delegate/shading/optics.py).
//
// Conventions:
//   to_light  L: unit vector from the shaded point towards the light.
//   n         outward unit surface normal (either side works: it is face-forwarded).
//   I = −L is the incident ray; n_f = faceforward(n, I, n), so dot(n_f, I) ≤ 0.
//   R (returned) is the unit direction along which the SH irradiance is looked up at the
//   shaded point: R = −T for the refracted ray T, i.e. it points back towards where the
//   light comes from. R = L when ior = 1.
//   refract_*: eta is GLSL refract()'s η = n_incident / n_transmitted.
//   fresnel_dielectric / schlick: eta is pbrt's η = n_transmitted / n_incident (ior for
//   light entering the medium from air, 1/ior leaving it) — the reciprocal.
// Modes:
//   REFRACT_OFF    R = L.
//   REFRACT_ENTER  light crosses into the medium: η = 1/ior ≤ 1, never total internal
//                  reflection (TIR); R lies within asin(1/ior) of n_f. R jumps by
//                  180° − 2·asin(1/ior) where n·L changes sign (n_f flips sides);
//                  PAPER mode is continuous there (R → L at grazing from both sides).
//   REFRACT_PAPER  the literal reading η = ior > 1 (light leaving the medium). Past the
//                  critical angle asin(1/ior) (50.3° for 1.3) refract() returns the zero
//                  vector, which the SH would turn into a constant and a seam; the k = 0
//                  limit (the grazing tangent normalize(η·I − η·dot(n_f, I)·n_f)) is used
//                  instead, so R is continuous across the critical angle.
#ifndef HDJADE_OPTICS_GLSL
#define HDJADE_OPTICS_GLSL

#define REFRACT_OFF 0
#define REFRACT_ENTER 1
#define REFRACT_PAPER 2

// GLSL refract() with k clamped at 0: the grazing solution replaces TIR's zero vector.
vec3 refract_continuous(vec3 incident, vec3 n_f, float eta)
{
    float cos_i = dot(n_f, incident);
    float k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    return normalize(eta * incident - (eta * cos_i + sqrt(max(k, 0.0))) * n_f);
}

vec3 refract_light(vec3 to_light, vec3 n, float ior, int mode)
{
    if (mode == REFRACT_OFF)
        return to_light;
    vec3 incident = -to_light;
    vec3 n_f = faceforward(n, incident, n);
    float eta = (mode == REFRACT_PAPER) ? ior : 1.0 / ior;
    return -refract_continuous(incident, n_f, eta);
}

// cos²θt = 1 − sin²θi / η² for η = n_t / n_i (≤ 0: total internal reflection).
float cos_transmitted_squared(float cos_i, float eta)
{
    return 1.0 - (1.0 - cos_i * cos_i) / (eta * eta);
}

// Exact unpolarised Fresnel reflectance (pbrt's FrDielectric): |cos θi| = cos_i (sign
// ignored), η = n_t / n_i; 1 under TIR (and at exactly grazing incidence).
float fresnel_dielectric(float cos_i, float eta)
{
    cos_i = abs(cos_i);
    float cos_t2 = cos_transmitted_squared(cos_i, eta);
    if (cos_t2 <= 0.0)
        return 1.0;
    float cos_t = sqrt(cos_t2);
    float r_parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    float r_perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (r_parallel * r_parallel + r_perpendicular * r_perpendicular);
}

// Schlick: F0 + (1−F0)(1−cos)^5 with F0 = ((η−1)/(η+1))², η = n_t / n_i; for η < 1
// (leaving the denser medium) cos is cos θt and TIR returns 1.
float schlick(float cos_i, float eta)
{
    const float SCHLICK_EXPONENT = 5.0;  // dimensionless
    cos_i = abs(cos_i);
    float f0 = (eta - 1.0) / (eta + 1.0);
    f0 *= f0;
    float cos_c = cos_i;
    if (eta < 1.0) {
        float cos_t2 = cos_transmitted_squared(cos_i, eta);
        if (cos_t2 <= 0.0)
            return 1.0;
        cos_c = sqrt(cos_t2);
    }
    return f0 + (1.0 - f0) * pow(1.0 - cos_c, SCHLICK_EXPONENT);
}

#endif
