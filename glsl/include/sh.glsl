// Order-2 real spherical harmonics, exact cube-texel solid angle and irradiance
// (numpy twin: delegate/shading/sh.py).
//
// Coefficient index k: 0 Y00; 1 Y1−1 (y); 2 Y10 (z); 3 Y11 (x); 4 Y2−2 (xy); 5 Y2−1 (yz);
// 6 Y20; 7 Y21 (xz); 8 Y22. Directions are unit vectors; SH coefficients are radiance
// integrals L_k = ∫ L(ω) Y_k(ω) dω, so irradiance is in radiance × sr units.
//
// SH_ORDER (define before including; default 2): 1 → sh_irradiance uses only the first
// 4 coefficients, 2 → all 9.
#ifndef HDJADE_SH_GLSL
#define HDJADE_SH_GLSL

#ifndef SH_ORDER
#define SH_ORDER 2
#endif
#define SH_COEFFICIENT_COUNT 9

// basis normalisation constants (dimensionless), DESIGN §2.3
const float SH_Y00 = 0.282095;
const float SH_Y1 = 0.488603;
const float SH_Y2_OFF_DIAGONAL = 1.092548;  // Y2−2, Y2−1, Y21
const float SH_Y20 = 0.315392;
const float SH_Y22 = 0.546274;
// Ramamoorthi & Hanrahan 2001 eq. 13 constants (dimensionless)
const float SH_C1 = 0.429043;
const float SH_C2 = 0.511664;
const float SH_C3 = 0.743125;
const float SH_C4 = 0.886227;
const float SH_C5 = 0.247708;

void sh_basis(vec3 d, out float basis[SH_COEFFICIENT_COUNT])
{
    basis[0] = SH_Y00;
    basis[1] = SH_Y1 * d.y;
    basis[2] = SH_Y1 * d.z;
    basis[3] = SH_Y1 * d.x;
    basis[4] = SH_Y2_OFF_DIAGONAL * d.x * d.y;
    basis[5] = SH_Y2_OFF_DIAGONAL * d.y * d.z;
    basis[6] = SH_Y20 * (3.0 * d.z * d.z - 1.0);
    basis[7] = SH_Y2_OFF_DIAGONAL * d.x * d.z;
    basis[8] = SH_Y22 * (d.x * d.x - d.y * d.y);
}

// Exact solid angle (sr) of the cube-face texel centred at uv ∈ (−1, 1)² with half-size
// h = 1/N. Equals DESIGN's A(x,y) = atan2(x·y, √(x²+y²+1)) corner sum, but that sum
// subtracts four O(1) angles to get an O(h²) result (float32 relative error ~1e-8·N²);
// here the texel's planar quad on z = 1 is split into two triangles whose solid angles
// come from Van Oosterom & Strackee (1983): tan(Ω/2) = |a·(b×c)| / (abc + (a·b)c +
// (a·c)b + (b·c)a). For corners on the plane z = 1 the triple product is twice the
// triangle's area, (2h)², free of cancellation, and every denominator term is positive.
// atan(x) for 0 ≤ x ≤ 1 to ~1e-9 absolute: Mesa llvmpipe's built-in atan is off by
// up to 3e-6 rad, which alone would bias the coefficients by 2e-5. One half-angle step
// atan(x) = 2·atan(x / (1 + √(1+x²))) brings the argument to ≤ tan(π/8), then the odd
// Taylor series to y^(2·SH_ATAN_TERMS−1) (truncation < 1e-9 for y ≤ 0.42).
#define SH_ATAN_TERMS 12
float sh_precise_atan(float x)
{
    float y = x / (1.0 + sqrt(1.0 + x * x));
    float y2 = y * y;
    float sum = 0.0;
    for (int k = SH_ATAN_TERMS - 1; k >= 0; --k)  // Horner, highest order first
        sum = 1.0 / float(2 * k + 1) - y2 * sum;
    return 2.0 * y * sum;
}

float sh_triangle_solid_angle(vec3 a, vec3 b, vec3 c, float triple_product)
{
    float la = length(a), lb = length(b), lc = length(c);
    // > 0 for every cube texel (a 1×1 face has a·c = −1 but a sum of 4√3), so the
    // argument tan(Ω/2) lies in [0, 1/√3]
    float denominator = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    return 2.0 * sh_precise_atan(triple_product / denominator);
}

float texel_solid_angle(vec2 uv, float h)
{
    vec3 p00 = vec3(uv.x - h, uv.y - h, 1.0);
    vec3 p10 = vec3(uv.x + h, uv.y - h, 1.0);
    vec3 p11 = vec3(uv.x + h, uv.y + h, 1.0);
    vec3 p01 = vec3(uv.x - h, uv.y + h, 1.0);
    float triple_product = 4.0 * h * h;  // (2h)²: twice each right triangle's area
    return sh_triangle_solid_angle(p00, p10, p11, triple_product)
         + sh_triangle_solid_angle(p00, p11, p01, triple_product);
}

// Irradiance at unit normal n from radiance coefficients L (R&H eq. 13), clamped ≥ 0
// (the order-2 reconstruction rings negative opposite a small source).
vec3 sh_irradiance(vec3 L[SH_COEFFICIENT_COUNT], vec3 n)
{
    vec3 e = SH_C4 * L[0] + 2.0 * SH_C2 * (L[3] * n.x + L[1] * n.y + L[2] * n.z);
#if SH_ORDER >= 2
    e += SH_C1 * L[8] * (n.x * n.x - n.y * n.y) + SH_C3 * L[6] * n.z * n.z - SH_C5 * L[6]
       + 2.0 * SH_C1 * (L[4] * n.x * n.y + L[7] * n.x * n.z + L[5] * n.y * n.z);
#endif
    return max(e, vec3(0.0));
}

#endif
