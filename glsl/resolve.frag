#version 430
// GPU resolve of the forward pass: S×S supersamples → one pixel per requested AOV
// (numpy twin: delegate/frame.py::resolve_reference; the per-AOV code is generated
// from that module's table, which states the rules):
// colour-like AOVs box-averaged, normal renormalised, depth the nearest covered sample,
// primId the pixel's top-left sample, thickness the coverage-weighted mean.
//
// The resolved target is written top row first (texel row y = image row y from the
// top), so a plain readback yields the image in Frame order. Defines: HAS_<ATTACHMENT>
// for the forward attachments bound, LOC_<AOV> for the output location of each AOV;
// AUX_* (aux channel indices), FAR_DEPTH and NO_PRIM come from delegate/frame.py;
// HALF_OUTPUT: colour-like AOVs go to half targets, rounded to nearest first.
#include "include/half_rounding.glsl"

#ifdef HALF_OUTPUT
#define STORE(v) round_to_half(v)
#else
#define STORE(v) (v)
#endif

uniform int u_samples;              // S: supersamples per pixel side
uniform int u_rows;                 // resolved height in pixels (for the vertical flip)

#include "generated/aov_resolve_inputs.glsl"

// Box mean of the pixel's samples, top sample row first, left to right (the twin's order).
vec4 box_mean(sampler2D tex, ivec2 top_left) {
    vec4 sum = vec4(0.0);
    for (int sy = 0; sy < u_samples; ++sy)
        for (int sx = 0; sx < u_samples; ++sx)
            sum += texelFetch(tex, top_left + ivec2(sx, -sy), 0);
    return sum / float(u_samples * u_samples);
}

#ifdef DOME_BACKGROUND
// The dome seen where the samples left the colour uncovered (premultiplied "over": the
// box-filtered edge keeps its coverage), along the pixel centre's view ray.
#include "include/dome.glsl"
uniform mat4 u_world_from_clip;     // the (tile) view's inverse
uniform mat3 u_dome_from_world;     // the dome's frame
uniform vec3 u_dome_radiance;       // colour dome: L; textured: the texels' scale
uniform bool u_dome_textured;
layout(binding = UNIT_DOME_TEXTURE) uniform sampler2D u_dome_texture;   // lat-long, bottom row first (t = 1 − v), repeat along u
uniform vec2 u_view_size;           // resolved pixels

vec3 dome_background(vec2 pixel) {
    vec2 ndc = vec2(pixel.x, u_view_size.y - pixel.y) / u_view_size * 2.0 - 1.0;
    vec4 near = u_world_from_clip * vec4(ndc, -1.0, 1.0);
    vec4 far = u_world_from_clip * vec4(ndc, 1.0, 1.0);
    vec3 d = normalize(u_dome_from_world * (far.xyz / far.w - near.xyz / near.w));
    vec3 L = u_dome_radiance;
    if (u_dome_textured)
        L *= textureLod(u_dome_texture, dome_latlong_uv(d) * vec2(1.0, -1.0) + vec2(0.0, 1.0),
                        0.0).rgb;
    return L;
}
#endif

vec4 normalized(vec4 v) {
    float len = length(v.xyz);
    return vec4(len > 0.0 ? v.xyz / max(len, 1e-12) : vec3(0.0), 0.0);
}

#ifdef HAS_AUX
// the aux filters (delegate/frame.py): nearest covered depth, the top-left sample's prim
// id, the coverage-weighted mean thickness
float aux_nearest_depth(ivec2 top_left) {
    float depth = FAR_DEPTH;
    for (int sy = 0; sy < u_samples; ++sy)
        for (int sx = 0; sx < u_samples; ++sx) {
            vec4 a = texelFetch(u_aux, top_left + ivec2(sx, -sy), 0);
            if (a[AUX_COVERAGE] > 0.0) depth = min(depth, a[AUX_DEPTH]);
        }
    return depth;
}

float aux_first_prim(ivec2 top_left) {
    vec4 first = texelFetch(u_aux, top_left, 0);
    return first[AUX_COVERAGE] > 0.0 ? first[AUX_PRIM] : NO_PRIM;
}

float aux_coverage_mean(ivec2 top_left) {
    float weighted = 0.0, coverage = 0.0;
    for (int sy = 0; sy < u_samples; ++sy)
        for (int sx = 0; sx < u_samples; ++sx) {
            vec4 a = texelFetch(u_aux, top_left + ivec2(sx, -sy), 0);
            weighted += a[AUX_THICKNESS] * a[AUX_COVERAGE];
            coverage += a[AUX_COVERAGE];
        }
    return weighted / max(coverage, 1e-12);
}
#endif

// the colour's uncovered share shows the dome (DOME_BACKGROUND)
vec4 with_background(vec4 color) {
#ifdef DOME_BACKGROUND
    return vec4(color.rgb + (1.0 - color.a) * dome_background(gl_FragCoord.xy), 1.0);
#else
    return color;
#endif
}

#include "generated/aov_resolve.glsl"

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    // the forward target is bottom-up: image row p.y's top sample row is this one
    ivec2 top_left = ivec2(p.x * u_samples, (u_rows - p.y) * u_samples - 1);
    resolve_aovs(top_left);
}
