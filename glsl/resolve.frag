#version 430
// GPU resolve of the forward pass: S×S supersamples → one pixel per requested AOV
// (numpy twin: delegate/render/aovs.py::resolve_reference, which states the rules):
// colour-like AOVs box-averaged, normal renormalised, depth the nearest covered sample,
// primId the pixel's top-left sample, thickness the coverage-weighted mean.
//
// The resolved target is written top row first (texel row y = image row y from the
// top), so a plain readback yields the image in Frame order. Defines: HAS_<ATTACHMENT>
// for the forward attachments bound, LOC_<AOV> for the output location of each AOV;
// AUX_* (aux channel indices), FAR_DEPTH and NO_PRIM come from delegate/render/aovs.py;
// HALF_OUTPUT: colour-like AOVs go to half targets, rounded to nearest first.
#include "include/half_rounding.glsl"

#ifdef HALF_OUTPUT
#define STORE(v) round_to_half(v)
#else
#define STORE(v) (v)
#endif

uniform int u_samples;              // S: supersamples per pixel side
uniform int u_rows;                 // resolved height in pixels (for the vertical flip)

#ifdef HAS_COLOR
uniform sampler2D u_color;
#endif
#ifdef HAS_DIRECT
uniform sampler2D u_direct;
#endif
#ifdef HAS_TRANSLUCENCY
uniform sampler2D u_translucency;
#endif
#ifdef HAS_NORMAL
uniform sampler2D u_normal;
#endif
#ifdef HAS_AUX
uniform sampler2D u_aux;
#endif

#ifdef LOC_COLOR
layout(location = LOC_COLOR) out vec4 r_color;
#endif
#ifdef LOC_DIRECT
layout(location = LOC_DIRECT) out vec4 r_direct;
#endif
#ifdef LOC_TRANSLUCENCY
layout(location = LOC_TRANSLUCENCY) out vec4 r_translucency;
#endif
#ifdef LOC_NORMAL
layout(location = LOC_NORMAL) out vec4 r_normal;
#endif
#ifdef LOC_DEPTH
layout(location = LOC_DEPTH) out float r_depth;
#endif
#ifdef LOC_PRIMID
layout(location = LOC_PRIMID) out float r_primId;
#endif
#ifdef LOC_THICKNESS
layout(location = LOC_THICKNESS) out float r_thickness;
#endif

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
uniform sampler2D u_dome_texture;   // lat-long, bottom row first (t = 1 − v), repeat along u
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

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    // the forward target is bottom-up: image row p.y's top sample row is this one
    ivec2 top_left = ivec2(p.x * u_samples, (u_rows - p.y) * u_samples - 1);
#ifdef LOC_COLOR
    vec4 color = box_mean(u_color, top_left);
#ifdef DOME_BACKGROUND
    color = vec4(color.rgb + (1.0 - color.a) * dome_background(gl_FragCoord.xy), 1.0);
#endif
    r_color = STORE(color);
#endif
#ifdef LOC_DIRECT
    r_direct = STORE(box_mean(u_direct, top_left));
#endif
#ifdef LOC_TRANSLUCENCY
    r_translucency = STORE(box_mean(u_translucency, top_left));
#endif
#ifdef LOC_NORMAL
    vec3 n = box_mean(u_normal, top_left).xyz;
    float len = length(n);
    r_normal = STORE(vec4(len > 0.0 ? n / max(len, 1e-12) : vec3(0.0), 0.0));
#endif
#ifdef HAS_AUX
    float depth = FAR_DEPTH, weighted = 0.0, coverage = 0.0;
    for (int sy = 0; sy < u_samples; ++sy)
        for (int sx = 0; sx < u_samples; ++sx) {
            vec4 a = texelFetch(u_aux, top_left + ivec2(sx, -sy), 0);
            if (a[AUX_COVERAGE] > 0.0) depth = min(depth, a[AUX_DEPTH]);
            weighted += a[AUX_THICKNESS] * a[AUX_COVERAGE];
            coverage += a[AUX_COVERAGE];
        }
    vec4 first = texelFetch(u_aux, top_left, 0);
#endif
#ifdef LOC_DEPTH
    r_depth = depth;
#endif
#ifdef LOC_PRIMID
    r_primId = first[AUX_COVERAGE] > 0.0 ? first[AUX_PRIM] : NO_PRIM;
#endif
#ifdef LOC_THICKNESS
    r_thickness = weighted / max(coverage, 1e-12);
#endif
}
