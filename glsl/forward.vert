#version 430
// Forward pass: camera view, one draw per mesh, instanced over its instance transforms.
#include "include/common.glsl"
#include "include/instances.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_color;      // displayColor.rgb, displayOpacity
layout(location = 3) in vec2 in_uv;         // texture primvar (st), 0 when absent
#ifdef TSM_VERTEX_GLOW
// TSM_VERTEX_GLOW = the capture's slot count: each slot's tsm glow M and bounce at this
// vertex (tsm_vertex_glow.comp)
layout(location = 4) in vec4 in_tsm_glow0;
layout(location = 5) in vec4 in_tsm_bounce0;
#if TSM_VERTEX_GLOW > 1
layout(location = 6) in vec4 in_tsm_glow1;
layout(location = 7) in vec4 in_tsm_bounce1;
#endif
#if TSM_VERTEX_GLOW > 2
layout(location = 8) in vec4 in_tsm_glow2;
layout(location = 9) in vec4 in_tsm_bounce2;
#endif
#if TSM_VERTEX_GLOW > 3
layout(location = 10) in vec4 in_tsm_glow3;
layout(location = 11) in vec4 in_tsm_bounce3;
#endif
out vec3 v_tsm_glow[TSM_VERTEX_GLOW];       // read by include/translucency_tsm.glsl
out vec3 v_tsm_bounce[TSM_VERTEX_GLOW];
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
    v_tsm_glow[0] = in_tsm_glow0.rgb;
    v_tsm_bounce[0] = in_tsm_bounce0.rgb;
#if TSM_VERTEX_GLOW > 1
    v_tsm_glow[1] = in_tsm_glow1.rgb;
    v_tsm_bounce[1] = in_tsm_bounce1.rgb;
#endif
#if TSM_VERTEX_GLOW > 2
    v_tsm_glow[2] = in_tsm_glow2.rgb;
    v_tsm_bounce[2] = in_tsm_bounce2.rgb;
#endif
#if TSM_VERTEX_GLOW > 3
    v_tsm_glow[3] = in_tsm_glow3.rgb;
    v_tsm_bounce[3] = in_tsm_bounce3.rgb;
#endif
#endif
    gl_Position = u_clip_from_world * world;
}
