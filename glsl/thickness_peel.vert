#version 430
// Peeled-thickness pass: shadow.vert plus the world normal, which tells whether a face
// is an entry (facing the light) or an exit. One instanced draw fills every tile.
#include "include/common.glsl"
#include "include/instances.glsl"
#include "include/tiles.glsl"
#include "include/lights.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;


uniform int u_tile_count;
uniform int u_tile_light[MAX_SHADOW_TILES];   // light index of each tile

out vec3 v_world;
out vec3 v_normal;
flat out int v_light;

void main() {
    int tile = gl_InstanceID % u_tile_count;
    InstanceXform inst = instance_xform(gl_InstanceID / u_tile_count);
    vec4 world = inst.world_from_object * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(inst.normal_from_object) * in_normal;
    v_light = u_tile_light[tile];
    vec4 clip = u_shadow_clip_from_world[tile] * world;
    set_tile_clip_distances(clip);
    gl_Position = clip_to_rect(clip, u_shadow_tile_rect[tile], u_shadow_atlas_size);
}
