// Shared constants and helpers. Units are named where they matter.
#ifndef HDJADE_COMMON_GLSL
#define HDJADE_COMMON_GLSL

const float PI = 3.14159265358979323846;
const float INV_PI = 0.31830988618379067154;

// Per-instance transforms of a GPU mesh (std430): world_from_object and its normal matrix.
struct InstanceXform {
    mat4 world_from_object;
    mat4 normal_from_object;   // inverse-transpose of the upper 3x3, in a mat4 for alignment
};

#endif
