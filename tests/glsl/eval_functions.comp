#version 430
// Test harness: evaluates one include function per item of an input SSBO and writes its
// result to an output SSBO, so tests can compare it with the numpy twin.
// FUNC selects the function (values below); each item has IN_VEC4S input vec4s and
// OUT_VEC4S output vec4s (set by the test). Modes travel as floats and are rounded.
#include "include/cube_faces.glsl"
#include "include/sh.glsl"
#include "include/optics.glsl"
#include "include/attenuation.glsl"
#include "include/half_rounding.glsl"
#include "include/medium.glsl"
#define TSM_NO_FRAGMENT                  // a compute shader: no gl_FragCoord
#include "include/translucency_tsm.glsl"

#define FUNC_CUBE_FACE_DIRECTION 0   // in (face, s, t, -)             out (dir, 0)
#define FUNC_SH_BASIS 1              // in (dir, -)                    out 3 × 3 basis values
#define FUNC_SH_IRRADIANCE 2         // in (n, -), coeff SSBO          out (E, 0)
#define FUNC_TEXEL_SOLID_ANGLE 3     // in (u, v, h, -)                out (Δω, 0, 0, 0)
#define FUNC_REFRACT_LIGHT 4         // in (L, ior), (n, mode)         out (R, 0)
#define FUNC_FRESNEL 5               // in (cos_i, eta, -, -)          out (F, schlick, 0, 0)
#define FUNC_ATTENUATION 6           // in (d, mode), σ_s, σ_a         out (value, 0)
#define FUNC_ROUND_TO_HALF 7         // in (x, y, z, w)                out (4 × nearest half)
#define FUNC_MEDIUM_H 8              // in (mu, -), (albedo, -)        out (H, 0)
#define FUNC_MEDIUM_BRDF 9           // in (cos_in, cos_out, -), (albedo) out (f, 0)
#define FUNC_SLAB_FACTOR 10          // in (chord, -), σ_s, σ_a        out (keep, 0)
#define FUNC_SLAB_TRANSMISSION 13    // in (chord, -), σ_s, σ_a        out (pass, 0)
#define FUNC_TSM_KERNEL 11           // in x_o, n_o, x_i, L, σ_s, σ_a  out (K, 0)
#define FUNC_TSM_GATHER 12           // in (x_o, subset), n_o, L, σ_s, σ_a out (M, 0), (bounce, 0) (capture bound)
#define FUNC_TSM_CLOSURE 14          // in (ρ, F)                      out (Σ(ρF)ⁿ, 0)

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Inputs { vec4 inputs[]; };
layout(std430, binding = 1) writeonly buffer Outputs { vec4 outputs[]; };
layout(std430, binding = 2) readonly buffer Coefficients { vec4 coefficients[]; };
uniform int u_count;

void main()
{
    int item = int(gl_GlobalInvocationID.x);
    if (item >= u_count)
        return;
    int i = item * IN_VEC4S;
    int o = item * OUT_VEC4S;
#if FUNC == FUNC_CUBE_FACE_DIRECTION
    vec4 a = inputs[i];
    outputs[o] = vec4(cube_face_direction(int(round(a.x)), a.yz), 0.0);
#elif FUNC == FUNC_SH_BASIS
    float basis[SH_COEFFICIENT_COUNT];
    sh_basis(inputs[i].xyz, basis);
    for (int k = 0; k < 3; ++k)
        outputs[o + k] = vec4(basis[3 * k], basis[3 * k + 1], basis[3 * k + 2], 0.0);
#elif FUNC == FUNC_SH_IRRADIANCE
    vec3 L[SH_COEFFICIENT_COUNT];
    for (int k = 0; k < SH_COEFFICIENT_COUNT; ++k)
        L[k] = coefficients[k].xyz;
    outputs[o] = vec4(sh_irradiance(L, inputs[i].xyz), 0.0);
#elif FUNC == FUNC_TEXEL_SOLID_ANGLE
    vec4 a = inputs[i];
    outputs[o] = vec4(texel_solid_angle(a.xy, a.z), 0.0, 0.0, 0.0);
#elif FUNC == FUNC_REFRACT_LIGHT
    vec4 a = inputs[i], b = inputs[i + 1];
    outputs[o] = vec4(refract_light(a.xyz, b.xyz, a.w, int(round(b.w))), 0.0);
#elif FUNC == FUNC_FRESNEL
    vec4 a = inputs[i];
    outputs[o] = vec4(fresnel_dielectric(a.x, a.y), schlick(a.x, a.y), 0.0, 0.0);
#elif FUNC == FUNC_ATTENUATION
    vec4 a = inputs[i];
    outputs[o] = vec4(thickness_attenuation(a.x, inputs[i + 1].xyz, inputs[i + 2].xyz,
                                            int(round(a.y))), 0.0);
#elif FUNC == FUNC_ROUND_TO_HALF
    outputs[o] = round_to_half(inputs[i]);
#elif FUNC == FUNC_MEDIUM_H
    outputs[o] = vec4(medium_h(inputs[i].x, inputs[i + 1].xyz), 0.0);
#elif FUNC == FUNC_MEDIUM_BRDF
    outputs[o] = vec4(medium_brdf(inputs[i].x, inputs[i].y, inputs[i + 1].xyz), 0.0);
#elif FUNC == FUNC_SLAB_FACTOR
    outputs[o] = vec4(medium_slab_factor(inputs[i].x, inputs[i + 1].xyz, inputs[i + 2].xyz), 0.0);
#elif FUNC == FUNC_SLAB_TRANSMISSION
    outputs[o] = vec4(medium_slab_transmission(inputs[i].x, inputs[i + 1].xyz, inputs[i + 2].xyz),
                      0.0);
#elif FUNC == FUNC_TSM_KERNEL
    outputs[o] = vec4(tsm_kernel(inputs[i].xyz, inputs[i + 1].xyz, inputs[i + 2].xyz,
                                 inputs[i + 3].xyz, inputs[i + 4].xyz, inputs[i + 5].xyz), 0.0);
#elif FUNC == FUNC_TSM_GATHER
    vec3 bounce;
    outputs[o] = vec4(tsm_gather(0, tsm_texel(0, inputs[i].xyz), inputs[i].xyz,
                                 inputs[i + 1].xyz, inputs[i + 2].xyz,
                                 inputs[i + 3].xyz, inputs[i + 4].xyz, int(round(inputs[i].w)),
                                 true, bounce), 0.0);
    outputs[o + 1] = vec4(bounce, 0.0);
#elif FUNC == FUNC_TSM_CLOSURE
    outputs[o] = vec4(tsm_interreflection_closure(inputs[i].xyz, inputs[i].w), 0.0);
#endif
}
