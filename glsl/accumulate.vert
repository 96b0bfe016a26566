#version 430
// Accumulation pass (Banterle & Chalmers 2006, step 1): the translucent prim seen from
// the accumulation point x_a through the 6 faces of a cube, once per light band.
// Instance k: mesh instance k / (6·D), face (k % 6), light band u_first_band + (k / 6) % D
// for the D = u_drawn_bands bands being redrawn (all L of them, or one light's).
#include "include/common.glsl"
#include "include/instances.glsl"
#include "include/tiles.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;


uniform mat4 u_face_clip_from_world[6];   // 90° cameras at x_a, GL cube-face order
uniform int u_band_count;                 // L: light bands in the atlas
uniform int u_first_band;                 // first band drawn
uniform int u_drawn_bands;                // D: bands drawn

out vec3 v_world;
out vec3 v_normal;
flat out int v_band;

void main() {
    int per_mesh = 6 * u_drawn_bands;
    int face = gl_InstanceID % 6;
    v_band = u_first_band + (gl_InstanceID / 6) % u_drawn_bands;
    InstanceXform inst = instance_xform(gl_InstanceID / per_mesh);
    vec4 world = inst.world_from_object * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(inst.normal_from_object) * in_normal;
    vec4 clip = u_face_clip_from_world[face] * world;
    set_tile_clip_distances(clip);
    gl_Position = clip_to_tile(clip, ivec2(face, v_band), ivec2(6, u_band_count));
}
