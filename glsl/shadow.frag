#version 430
// Writes the light's distance metric (world units); the depth test keeps the nearest.
#include "include/lights.glsl"

in vec3 v_world;
flat in int v_light;
layout(location = 0) out float out_metric;

void main() {
    out_metric = shadow_metric(v_light, v_world);
}
