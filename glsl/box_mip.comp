#version 430
// One box-filter mip level: each texel of level l + 1 is the mean of its 2×2 texels of
// level l — what glGenerateMipmap gives a power-of-two texture — written through image
// stores instead of the driver's mipmap path (whose first use in a process costs
// llvmpipe ~80 ms of shader JIT that Mesa's disk cache does not keep).
// Numpy twin: delegate/gl/mips.py box_level.
//
// Inputs:  u_src, level l of an rgba32f texture (bound as an image).
// Output:  u_dst, level l + 1 of the same texture. Dispatch ⌈size/8⌉ groups per axis.

layout(local_size_x = BOX_MIP_GROUP, local_size_y = BOX_MIP_GROUP) in;

layout(rgba32f, binding = IMAGE_MIP_SRC) uniform readonly image2D u_src;
layout(rgba32f, binding = IMAGE_MIP_DST) uniform writeonly image2D u_dst;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(u_dst))))
        return;
    ivec2 s = 2 * p;
    ivec2 t = min(s + 1, imageSize(u_src) - 1);   // a side of 1 texel averages itself
    vec4 sum = imageLoad(u_src, s) + imageLoad(u_src, ivec2(t.x, s.y))
             + imageLoad(u_src, ivec2(s.x, t.y)) + imageLoad(u_src, t);
    imageStore(u_dst, p, 0.25 * sum);
}
