// Where a capture slot sees its light from (passes/tsm_capture.py): origin = (to-light, 0)
// for a directional light (orthographic capture), (position, 1) for a local one
// (perspective). The slot's metric is the distance along the light or from it, and the
// direction towards the light at x follows (numpy twin: delegate/shading/tsm.py).
#ifndef HDJADE_TSM_ORIGIN_GLSL
#define HDJADE_TSM_ORIGIN_GLSL

float tsm_origin_metric(vec4 origin, vec3 x) {
    return origin.w > 0.5 ? length(x - origin.xyz) : dot(x, -origin.xyz);
}

vec3 tsm_origin_to_light(vec4 origin, vec3 x) {
    return origin.w > 0.5 ? normalize(origin.xyz - x) : origin.xyz;
}

#endif
