#version 430
// Peeled thickness: with additive blending and no depth test, every surface crossing of
// a light ray adds its signed light metric (world units): entries (faces towards the
// light) −metric, exits +metric. A texel then holds Σ exits − Σ entries: the length of
// the ray inside matter, air gaps excluded (all layers, depth peeling in one pass).
#include "include/lights.glsl"

in vec3 v_world;
in vec3 v_normal;
flat in int v_light;
layout(location = 0) out float out_inside;

void main() {
    LightSample s = light_sample(v_light, v_world);
    float metric = shadow_metric(v_light, v_world);
    out_inside = dot(v_normal, s.to_light) > 0.0 ? -metric : metric;
}
