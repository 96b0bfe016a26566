// Light evaluation and shadow-map lookups shared by the accumulate and forward passes.
//
// Units: distant lights carry irradiance (W/m² on a surface facing the light);
// local lights (sphere/point, rect, disk) carry radiant intensity (W/sr) and fall off
// as 1/r². Shadow maps store a *metric* in world units: the distance along the light
// direction for distant lights (orthographic), the radial distance from the light for
// local lights (6 perspective faces). The thickness d = metric(x) − stored metric is
// the distance travelled inside matter from the light's entry point x_in to x.
#ifndef HDJADE_LIGHTS_GLSL
#define HDJADE_LIGHTS_GLSL
#include "include/common.glsl"

// MAX_LIGHTS, MAX_SHADOW_TILES, SHADOW_FAR_METRIC (the metric cleared into shadow-map
// texels that see no caster, world units), the LIGHT_<TYPE> ids and the texture units
// come from the binding table (delegate/gl/bindings.py); each light type's sample
// function from its registry entry (delegate/lighting/kinds.py, generated/light_types.glsl).

// A grazing-angle cap on the slope-scaled shadow bias (tan of ~84°).
const float MAX_BIAS_SLOPE = 10.0;
// The focus tile serves points at least this many of its texels inside its edges (the
// PCF and soft-shadow taps stay in it).
const float FOCUS_EDGE_TEXELS = 24.0;

uniform int u_light_count;
uniform int u_light_type[MAX_LIGHTS];
uniform vec3 u_light_pos[MAX_LIGHTS];        // world position (local lights)
uniform vec3 u_light_axis[MAX_LIGHTS];       // distant: unit to-light; local: emission axis
uniform vec3 u_light_power[MAX_LIGHTS];      // distant: irradiance; local: intensity
uniform vec3 u_light_cone[MAX_LIGHTS];       // cos(outer), cos(inner), 1 = spot shaping on
uniform vec4 u_light_shape[MAX_LIGHTS];      // area lights: (X axis × half width, half height)
uniform vec2 u_light_weights[MAX_LIGHTS];    // inputs:diffuse, inputs:specular
uniform int u_light_shadow_tile[MAX_LIGHTS]; // first shadow tile, -1 = unshadowed
uniform int u_light_focus_tile[MAX_LIGHTS];  // a finer tile fitted to the focus, -1 = none
uniform float u_light_focus_texel[MAX_LIGHTS]; // its texel size (as u_light_texel_world)
uniform float u_light_texel_world[MAX_LIGHTS]; // shadow texel size: world units (distant),
                                               // world units per unit distance (local)
uniform mat4 u_shadow_clip_from_world[MAX_SHADOW_TILES];
uniform ivec3 u_shadow_tile_rect[MAX_SHADOW_TILES];  // each tile's (x, y, size) in texels
uniform ivec2 u_shadow_atlas_size;            // the atlas's width, height (texels)
layout(binding = UNIT_SHADOW_ATLAS) uniform sampler2D u_shadow_atlas;   // R32F metric
uniform float u_shadow_bias_texels;
uniform int u_shadow_pcf;                     // kernel radius in texels
uniform bool u_peeled_thickness;              // d = min(d, inside length without air gaps)
layout(binding = UNIT_THICKNESS_ATLAS) uniform sampler2D u_thickness_atlas; // R32F: Σ exit − Σ entry metrics (world units)

// Compile-time choices where the pass knows them (a software rasterizer runs both sides
// of every branch, uniform or not, so only code the compiler removes is saved):
// SHADOW_PCF_RADIUS and PEELED_THICKNESS replace their uniforms; the light loop passes
// each light's type and shadowed flag as constants (light_loop.glsl).
#ifdef SHADOW_PCF_RADIUS
#define PCF_RADIUS SHADOW_PCF_RADIUS
#else
#define PCF_RADIUS u_shadow_pcf
#endif
#ifdef PEELED_THICKNESS
#define USE_PEELED_THICKNESS (PEELED_THICKNESS != 0)
#else
#define USE_PEELED_THICKNESS u_peeled_thickness
#endif

struct LightSample {
    vec3 to_light;     // unit vector from the shaded point towards the light
    vec3 irradiance;   // at normal incidence (before the cosine), W/m²
};

// ShapingAPI's cone on the emission cosine (1 without shaping; numpy twin:
// lighting/kinds.py cone_factor)
float light_cone_factor(int i, float cos_emit) {
    return u_light_cone[i].z > 0.5 ? smoothstep(u_light_cone[i].x, u_light_cone[i].y, cos_emit)
                                   : 1.0;
}

// An area light's polygon seen from x (Lambert 1760): the vector irradiance of a polygon
// of unit radiance is F = ½ Σ_k θ_k ĝ_k over its edges (θ_k the angle the edge subtends,
// ĝ_k = unit(v_k × v_k+1), v the unit vectors to the corners), so n·F is the irradiance of
// any receiver normal n with the polygon above its horizon (F's sign: towards the polygon).
vec3 polygon_edge(vec3 a, vec3 b) {
    vec3 g = cross(a, b);
    float len = length(g);                  // θ = atan2(sin, cos): exact for small edges
    return len > 1e-20 ? g * (atan(len, dot(a, b)) / len) : vec3(0.0);
}

// A LightSample from a polygon's F: to_light = F/|F|, irradiance = (J / area)·|F| (its
// radiance L = J / area times the form factor), shaped by the cone at the centre.
LightSample polygon_sample(int i, vec3 x, vec3 f, float area) {
    LightSample s;
    vec3 v = u_light_pos[i] - x;
    float norm = length(f);
    s.to_light = norm > 0.0 ? f / norm : normalize(v);
    float cos_emit = dot(-normalize(v), u_light_axis[i]);
    bool front = dot(x - u_light_pos[i], u_light_axis[i]) > 0.0;
    s.irradiance = front ? u_light_power[i] * (0.5 * norm / max(area, 1e-20)
                                               * light_cone_factor(i, cos_emit)) : vec3(0.0);
    return s;
}

#include "generated/light_types.glsl"

LightSample light_sample(int i, vec3 x) { return light_sample_of_type(i, u_light_type[i], x); }

int shadow_face(vec3 v) {  // GL cube-face order +X −X +Y −Y +Z −Z by major axis
    vec3 a = abs(v);
    if (a.x >= a.y && a.x >= a.z) return v.x > 0.0 ? 0 : 1;
    if (a.y >= a.z) return v.y > 0.0 ? 2 : 3;
    return v.z > 0.0 ? 4 : 5;
}

float shadow_metric_of_type(int i, int type, vec3 x) {
    if (light_is_directional(type)) return dot(x, -u_light_axis[i]);
    return length(x - u_light_pos[i]);
}

float shadow_metric(int i, vec3 x) { return shadow_metric_of_type(i, u_light_type[i], x); }

// Where point x (normal n) falls in light i's shadow map: its tile, texel, metric and the
// bias of its visibility test. ``shadowed`` is false for an unshadowed light.
struct ShadowTexel {
    bool shadowed;
    ivec2 origin;      // the tile's first texel in the atlas
    ivec2 centre;      // x's texel in the tile (unclamped)
    ivec2 corner;      // the lower-left texel of the 2×2 around x (bilinear PCF)
    vec2 frac;         // x's position past that texel's centre, in texels ([0, 1)²)
    int size;          // the tile's texels per side
    float metric;      // x's distance metric (world units)
    float bias;        // world units
    float texel;       // world units per shadow texel at x
    float slope;       // the bias's slope term (tan of the light's incidence, capped)
};

// ``type`` and ``shadowed`` as the pass knows them (constants in the light loop).
ShadowTexel shadow_texel_of(int i, int type, bool shadowed, vec3 x, vec3 n, vec3 to_light) {
    ShadowTexel st;
    int first = u_light_shadow_tile[i];
    st.shadowed = shadowed;
    st.origin = ivec2(0);
    st.centre = ivec2(0);
    st.corner = ivec2(0);
    st.frac = vec2(0.0);
    st.size = 1;
    st.metric = 0.0;
    st.bias = 0.0;
    st.texel = 0.0;
    st.slope = 0.0;
    if (!st.shadowed) return st;
    int tile = first;
    float texel = u_light_texel_world[i];
    float scale = light_is_directional(type) ? 1.0 : length(x - u_light_pos[i]);
    if (!light_is_directional(type))
        tile += shadow_face(x - u_light_pos[i]);
    vec4 clip = u_shadow_clip_from_world[tile] * vec4(x, 1.0);
    // the focus tile where it holds x (a margin of FOCUS_EDGE_TEXELS inside its edges)
    int focus = u_light_focus_tile[i];
    if (focus >= 0) {
        vec4 fc = u_shadow_clip_from_world[focus] * vec4(x, 1.0);
        vec3 ndc = fc.xyz / fc.w;
        float inside = 1.0 - FOCUS_EDGE_TEXELS * 2.0 / float(u_shadow_tile_rect[focus].z);
        if (fc.w > 0.0 && all(lessThan(abs(ndc), vec3(inside, inside, 1.0)))) {
            tile = focus;
            clip = fc;
            texel = u_light_focus_texel[i];
        }
    }
    texel *= scale;
    vec2 uv = clip.xy / clip.w * 0.5 + 0.5;
    ivec3 rect = u_shadow_tile_rect[tile];
    st.origin = rect.xy;
    st.size = rect.z;
    st.centre = ivec2(floor(uv * float(rect.z)));
    vec2 at = uv * float(rect.z) - 0.5;
    st.corner = ivec2(floor(at));
    st.frac = at - floor(at);
    st.metric = shadow_metric_of_type(i, type, x);
    float cos_t = clamp(abs(dot(n, to_light)), 1e-3, 1.0);
    float slope = min(sqrt(1.0 - cos_t * cos_t) / cos_t, MAX_BIAS_SLOPE);
    // constant + slope-scaled bias; PCF taps k texels away see the slope k times more
    st.bias = texel * (u_shadow_bias_texels * (1.0 + slope) + float(PCF_RADIUS) * slope);
    st.texel = texel;
    st.slope = slope;
    return st;
}

ShadowTexel shadow_texel(int i, vec3 x, vec3 n, vec3 to_light) {
    return shadow_texel_of(i, u_light_type[i], u_light_shadow_tile[i] >= 0, x, n, to_light);
}

float shadow_stored(ShadowTexel st, ivec2 offset) {
    ivec2 p = clamp(st.centre + offset, ivec2(0), ivec2(st.size - 1));
    return texelFetch(u_shadow_atlas, st.origin + p, 0).r;
}

float shadow_lit_at(ShadowTexel st, ivec2 p) {
    p = clamp(p, ivec2(0), ivec2(st.size - 1));
    return (st.metric - texelFetch(u_shadow_atlas, st.origin + p, 0).r <= st.bias) ? 1.0 : 0.0;
}

// Visibility in [0, 1]: a percentage-closer box filter 2·pcf+1 texels wide centred on x
// itself, not on its texel: the (2·pcf+2)² tests weighted by how much of each texel the box
// covers (the edge rows and columns by x's fraction), so a shadow's edge moves smoothly with
// x instead of in texel steps (the stair notches a fine image resolves).
float shadow_visibility(ShadowTexel st) {
    if (!st.shadowed) return 1.0;
    float lit = 0.0;
    for (int dy = -PCF_RADIUS; dy <= PCF_RADIUS + 1; ++dy) {
        float wy = dy == -PCF_RADIUS ? 1.0 - st.frac.y : (dy == PCF_RADIUS + 1 ? st.frac.y : 1.0);
        for (int dx = -PCF_RADIUS; dx <= PCF_RADIUS + 1; ++dx) {
            float wx = dx == -PCF_RADIUS ? 1.0 - st.frac.x
                                         : (dx == PCF_RADIUS + 1 ? st.frac.x : 1.0);
            lit += wx * wy * shadow_lit_at(st, st.corner + ivec2(dx, dy));
        }
    }
    float width = float(2 * PCF_RADIUS + 1);
    return lit / (width * width);
}

// Soft shadows of a light with an angular size (percentage-closer soft shadows, Fernando
// 2005): the blockers' mean metric within reach, then a PCF whose radius is the penumbra
// (receiver − blocker)·tan α, α the source's angular radius as x sees it: a dome sample's
// cell, an area light's radius over its distance. u_light_soft[i] = (tan α of a
// directional source, a local source's radius, how far blockers are searched: world).
// SOFT_TAPS Poisson taps turned per point (noise the supersamples average).
uniform vec3 u_light_soft[MAX_LIGHTS];
#define SOFT_TAPS 16
const float SOFT_MAX_TEXELS = 24.0;        // penumbra radius cap (texels)
const vec2 SOFT_DISK[SOFT_TAPS] = vec2[](
    vec2(-0.942, -0.399), vec2(0.946, -0.769), vec2(-0.094, -0.929), vec2(0.345, 0.294),
    vec2(-0.916, 0.458), vec2(-0.815, -0.879), vec2(-0.383, 0.277), vec2(0.975, 0.756),
    vec2(0.443, -0.975), vec2(0.537, -0.474), vec2(-0.265, -0.419), vec2(0.792, 0.191),
    vec2(-0.242, 0.997), vec2(-0.814, 0.914), vec2(0.200, 0.786), vec2(0.144, -0.141));

float soft_angle(vec3 x) {                 // a per-point rotation in [0, 2π)
    return 6.2831853 * fract(52.9829189 * fract(dot(x, vec3(0.06711056, 0.00583715, 0.1731))));
}

float shadow_visibility_soft_at(int i, ShadowTexel st, vec3 x, float a) {
    if (!st.shadowed) return 1.0;
    vec3 soft = u_light_soft[i];
    float tan_a = soft.x + soft.y / max(st.metric, 1e-6);
    float reach = soft.z > 0.0 ? soft.z : st.metric;
    float search = clamp(tan_a * reach / st.texel, 1.0, SOFT_MAX_TEXELS);
    mat2 rot = mat2(cos(a), sin(a), -sin(a), cos(a));
    float blockers = 0.0, count = 0.0;
    for (int k = 0; k < SOFT_TAPS; ++k) {
        vec2 o = rot * SOFT_DISK[k] * search;
        float stored = shadow_stored(st, ivec2(round(o)));
        if (st.metric - stored > st.bias + length(o) * st.texel * st.slope) {
            blockers += stored;
            count += 1.0;
        }
    }
    if (count == 0.0) return 1.0;
    float penumbra = clamp((st.metric - blockers / count) * tan_a / st.texel, 1.0,
                           SOFT_MAX_TEXELS);
    float lit = 0.0;
    for (int k = 0; k < SOFT_TAPS; ++k) {
        vec2 o = rot * SOFT_DISK[k] * penumbra;
        float stored = shadow_stored(st, ivec2(round(o)));
        lit += (st.metric - stored <= st.bias + length(o) * st.texel * st.slope) ? 1.0 : 0.0;
    }
    return lit / float(SOFT_TAPS);
}

// The disk turned per point (fragments: noise their supersamples average).
float shadow_visibility_soft(int i, ShadowTexel st, vec3 x) {
    return shadow_visibility_soft_at(i, st, x, soft_angle(x));
}

// Thickness d (world units) from the light's entry point to x: one tap.
float shadow_thickness(ShadowTexel st) {
    if (!st.shadowed) return 0.0;
    float stored = shadow_stored(st, ivec2(0));
    // the bias that hides acne in the visibility test hides it in the thickness too
    float d = stored >= SHADOW_FAR_METRIC ? 0.0 : max(st.metric - stored - st.bias, 0.0);
    // passes/thickness_peel.py: the air gaps left out; exact for the last exit on the ray
    if (USE_PEELED_THICKNESS && d > 0.0)
        d = min(d, max(texelFetch(u_thickness_atlas, st.origin + st.centre, 0).r - st.bias, 0.0));
    return d;
}

// (visibility in [0,1], thickness d in world units) of point x with normal n for light i.
vec2 shadow_lookup(int i, vec3 x, vec3 n, vec3 to_light) {
    ShadowTexel st = shadow_texel(i, x, n, to_light);
    if (!st.shadowed) return vec2(1.0, 0.0);
    return vec2(shadow_visibility(st), shadow_thickness(st));
}

#endif
