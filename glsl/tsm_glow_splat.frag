#version 430
// The glow capture's texels (tsm_glow_splat.vert), summed by additive blending.
in vec3 v_world;
in vec3 v_normal;
in vec3 v_power;

layout(location = 0) out vec4 out_position;  // w·x, w
layout(location = 1) out vec4 out_power;     // emitted power (rgb), -
layout(location = 2) out vec4 out_normal;    // w·n, -

void main() {
    float w = (v_power.r + v_power.g + v_power.b) / 3.0;
    out_position = vec4(v_world * w, w);
    out_power = vec4(v_power, 0.0);
    out_normal = vec4(v_normal * w, 0.0);
}
