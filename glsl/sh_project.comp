#version 430
// SH projection of the accumulation atlas: one work group per light band reduces the
// band's 6·N² texels to 9 RGB radiance coefficients L_k = Σ radiance·Y_k(d)·Δω, with
// the exact texel solid angle Δω (numpy twin: delegate/shading/sh.py
// project_cubemap_atlas; atlas layout in include/cube_faces.glsl).
//
// Inputs:  u_atlas (sampler2D, read with texelFetch: any float colour texture works),
//          u_face_size (N, texels). Dispatch (light_count, 1, 1).
// Output:  binding SH_COEFFICIENT_BINDING, std430 vec4 coefficients[light·9 + k],
//          rgb in .xyz, .w = 0.
#include "include/cube_faces.glsl"
#include "include/sh.glsl"

#ifndef SH_PROJECT_GROUP_SIZE
#define SH_PROJECT_GROUP_SIZE 256  // invocations per work group; a power of two
#endif
#define SH_COEFFICIENT_BINDING 0

layout(local_size_x = SH_PROJECT_GROUP_SIZE) in;

layout(std430, binding = SSBO_SH_OUT) writeonly buffer ShCoefficients {
    vec4 coefficients[];
};

layout(binding = UNIT_SH_ATLAS) uniform sampler2D u_atlas;
uniform int u_face_size;  // N, texels per face side
uniform int u_first_band; // work group g projects band u_first_band + g

shared vec3 s_partial[SH_PROJECT_GROUP_SIZE];

void main()
{
    int light = u_first_band + int(gl_WorkGroupID.x);
    int lane = int(gl_LocalInvocationID.x);
    int n = u_face_size;
    int face_texels = n * n;
    float half_texel = 1.0 / float(n);  // h: half a texel in face coordinates [−1, 1]

    vec3 acc[SH_COEFFICIENT_COUNT];
    for (int k = 0; k < SH_COEFFICIENT_COUNT; ++k)
        acc[k] = vec3(0.0);

    // each lane strides over the band's texels
    for (int index = lane; index < CUBE_FACE_COUNT * face_texels; index += SH_PROJECT_GROUP_SIZE) {
        int face = index / face_texels;
        int within = index - face * face_texels;
        ivec2 texel = ivec2(within % n, within / n);
        vec2 sy = cube_texel_centre(texel, n);  // (s, y); t = −y
        vec3 dir = normalize(cube_face_direction(face, vec2(sy.x, -sy.y)));
        vec3 radiance = texelFetch(u_atlas, ivec2(face * n, light * n) + texel, 0).rgb;
        vec3 weighted = radiance * texel_solid_angle(sy, half_texel);
        float basis[SH_COEFFICIENT_COUNT];
        sh_basis(dir, basis);
        for (int k = 0; k < SH_COEFFICIENT_COUNT; ++k)
            acc[k] += weighted * basis[k];
    }

    // shared-memory tree reduction, one coefficient at a time (9·G·12 bytes would not
    // fit the 32 KiB minimum of shared memory with vec3 padding)
    for (int k = 0; k < SH_COEFFICIENT_COUNT; ++k) {
        s_partial[lane] = acc[k];
        memoryBarrierShared();
        barrier();
        for (int stride = SH_PROJECT_GROUP_SIZE / 2; stride > 0; stride /= 2) {
            if (lane < stride)
                s_partial[lane] += s_partial[lane + stride];
            memoryBarrierShared();
            barrier();
        }
        if (lane == 0)
            coefficients[light * SH_COEFFICIENT_COUNT + k] = vec4(s_partial[0], 0.0);
        barrier();
    }
}
