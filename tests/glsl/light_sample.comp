#version 430
// Test harness: each light type's sample function (include/light_<type>.glsl through the
// generated dispatcher) at the points of an input SSBO, for the numpy twins in
// delegate/lighting/kinds.py. Light u_light of the uniforms lights.glsl declares.
#include "include/common.glsl"
#include "include/lights.glsl"

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Inputs { vec4 points[]; };
layout(std430, binding = 1) writeonly buffer Outputs { vec4 outputs[]; };
uniform int u_count;
uniform int u_light;

void main() {
    int k = int(gl_GlobalInvocationID.x);
    if (k >= u_count)
        return;
    LightSample s = light_sample(u_light, points[k].xyz);
    outputs[2 * k] = vec4(s.to_light, 0.0);
    outputs[2 * k + 1] = vec4(s.irradiance, 0.0);
}
