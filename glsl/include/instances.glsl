// Per-instance transforms of the drawn mesh (GpuMesh.draw sets them).
//
// A mesh with one instance reads them from two uniforms; an instanced mesh from the
// Instances storage buffer. Both hold the same matrices: the uniform path exists because
// a software rasterizer's vertex shader pays a per-lane gather for every storage-buffer
// load (llvmpipe: ~30 ms of a 69K-triangle pass, measured), and uniforms are scalars.
#ifndef HDJADE_INSTANCES_GLSL
#define HDJADE_INSTANCES_GLSL
#include "include/common.glsl"

layout(std430, binding = SSBO_INSTANCES) readonly buffer Instances { InstanceXform instances[]; };
uniform bool u_single_instance;        // the mesh has one instance: use the uniforms
uniform mat4 u_world_from_object;      // its world_from_object
uniform mat4 u_normal_from_object;     // its normal matrix (inverse transpose, in a mat4)

InstanceXform instance_xform(int mesh_instance) {
    if (u_single_instance)
        return InstanceXform(u_world_from_object, u_normal_from_object);
    return instances[mesh_instance];
}

#endif
