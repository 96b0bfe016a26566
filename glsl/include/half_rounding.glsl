// Round to the nearest float16 value, ties to even (numpy's float32 → float16, the
// conversion the EXR writer used to do on the CPU), returned as a float32 that a half
// render target then stores exactly. Drivers may convert by truncation (llvmpipe does:
// a bias of half an ulp towards zero).
#ifndef HDJADE_HALF_ROUNDING_GLSL
#define HDJADE_HALF_ROUNDING_GLSL

const float HALF_MIN_NORMAL = 6.103515625e-05;  // 2^-14
const float HALF_SUBNORMAL_STEPS = 16777216.0;  // 2^24: one step of the subnormal range
const float HALF_OVERFLOW = 65520.0;            // rounds to infinity at and above this
const uint HALF_DROPPED_BITS = 13u;             // float32 mantissa bits a half lacks

float round_to_half(float x) {
    float a = abs(x);
    if (isnan(x)) return x;
    if (a >= HALF_OVERFLOW) return uintBitsToFloat((floatBitsToUint(x) & 0x80000000u) | 0x7F800000u);
    if (a < HALF_MIN_NORMAL) return sign(x) * (roundEven(a * HALF_SUBNORMAL_STEPS) / HALF_SUBNORMAL_STEPS);
    uint b = floatBitsToUint(x);
    uint half_ulp = (1u << (HALF_DROPPED_BITS - 1u)) - 1u;         // 0x0FFF
    b += half_ulp + ((b >> HALF_DROPPED_BITS) & 1u);               // ties to even
    return uintBitsToFloat(b & ~((1u << HALF_DROPPED_BITS) - 1u));
}

vec4 round_to_half(vec4 v) {
    return vec4(round_to_half(v.x), round_to_half(v.y), round_to_half(v.z), round_to_half(v.w));
}

#endif
