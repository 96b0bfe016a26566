// Shared constants and helpers. Units are named where they matter.
#ifndef HDJADE_COMMON_GLSL
#define HDJADE_COMMON_GLSL

const float PI = 3.14159265358979323846;
const float INV_PI = 0.31830988618379067154;

// Per-instance transforms of a GPU mesh (std430): world_from_object and its normal matrix.
// Column 3 of normal_from_object is free (only its upper 3x3 is a normal matrix): it holds
// the instance's displayColor (rgb, linear) with w = 1, or (0, 0, 0, 0) for "use the
// vertex colours" (gpu_mesh.instance_block; a per-instance primvar, instance_looks.py).
struct InstanceXform {
    mat4 world_from_object;
    mat4 normal_from_object;   // inverse-transpose of the upper 3x3, in a mat4 for alignment
};

vec4 instance_color(InstanceXform inst, vec4 vertex_color) {
    vec4 tint = inst.normal_from_object[3];
    return tint.w > 0.5 ? vec4(tint.rgb, vertex_color.a) : vertex_color;
}

#endif
