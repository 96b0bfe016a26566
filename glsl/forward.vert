#version 430
// Forward pass: camera view, one draw per mesh, instanced over its instance transforms.
#include "include/common.glsl"
#include "include/instances.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_color;      // displayColor.rgb, displayOpacity
layout(location = 3) in vec2 in_uv;         // texture primvar (st), 0 when absent
#ifdef TSM_VERTEX_GLOW
// the tsm glow gathered at this vertex (tsm_vertex_glow.comp): M of each of the first
// TSM_VERTEX_GLOW slots (the stage's lights), and what every slot adds once — the bounce
// of all of them and a dome's samples' glow (their share already weighed per vertex)
#include "generated/glow_attributes.glsl"
#endif

uniform mat4 u_clip_from_world;

out vec3 v_world;
out vec3 v_normal;
out vec4 v_color;
out vec2 v_uv;

void main() {
    InstanceXform inst = instance_xform(gl_InstanceID);
    vec4 world = inst.world_from_object * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(inst.normal_from_object) * in_normal;
    v_color = instance_color(inst, in_color);
    v_uv = in_uv;
#ifdef TSM_VERTEX_GLOW
    copy_glow_attributes();
#endif
    gl_Position = u_clip_from_world * world;
}
