#version 430
// Shadow pass: one instanced draw fills the shadow tiles being redrawn (all of them, or
// those of the lights that changed). Instance k draws mesh instance k / u_tile_count into
// tile u_draw_tiles[k % u_tile_count].
#include "include/common.glsl"
#include "include/instances.glsl"
#include "include/tiles.glsl"
#include "include/lights.glsl"

layout(location = 0) in vec3 in_position;


uniform int u_tile_count;                     // tiles drawn
uniform int u_draw_tiles[MAX_SHADOW_TILES];   // atlas tile of each drawn tile
uniform int u_tile_light[MAX_SHADOW_TILES];   // light index of each atlas tile

out vec3 v_world;
flat out int v_light;

void main() {
    int tile = u_draw_tiles[gl_InstanceID % u_tile_count];
    InstanceXform inst = instance_xform(gl_InstanceID / u_tile_count);
    vec4 world = inst.world_from_object * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_light = u_tile_light[tile];
    vec4 clip = u_shadow_clip_from_world[tile] * world;
    set_tile_clip_distances(clip);
    gl_Position = clip_to_rect(clip, u_shadow_tile_rect[tile], u_shadow_atlas_size);
}
