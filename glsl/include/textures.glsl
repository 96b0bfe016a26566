// UsdUVTexture sampling for the forward pass (delegate/render/textures.py binds them).
// value = texel · scale + bias; wrap modes repeat/clamp/mirror/black; UsdTransform2d as a
// 2×3 affine (rows) applied to the primvar uv.
#ifndef HDJADE_TEXTURES_GLSL
#define HDJADE_TEXTURES_GLSL

#define SLOT_DIFFUSE 0
#define SLOT_EMISSIVE 1
#define SLOT_ROUGHNESS 2
#define SLOT_METALLIC 3
#define SLOT_OPACITY 4
#define SLOT_NORMAL 5
#define CHANNEL_RGB -1
#define WRAP_REPEAT 0
#define WRAP_CLAMP 1
#define WRAP_MIRROR 2
#define WRAP_BLACK 3

layout(binding = UNIT_MATERIAL_FIRST) uniform sampler2D u_tex[TEX_SLOTS];
uniform bool u_tex_on[TEX_SLOTS];
uniform vec4 u_tex_scale[TEX_SLOTS];
uniform vec4 u_tex_bias[TEX_SLOTS];
uniform int u_tex_channel[TEX_SLOTS];        // CHANNEL_RGB or 0..3 (r g b a)
uniform ivec2 u_tex_wrap[TEX_SLOTS];         // WRAP_* for s, t
uniform vec3 u_tex_uv_rows[TEX_SLOTS * 2];   // UsdTransform2d, rows of a 2×3 affine

float wrap_coord(float x, int mode) {
    if (mode == WRAP_MIRROR) return 1.0 - abs(mod(x, 2.0) - 1.0);
    if (mode == WRAP_CLAMP || mode == WRAP_BLACK) return clamp(x, 0.0, 1.0);
    return x;                                  // WRAP_REPEAT: the sampler repeats
}

bool outside_unit(float x) { return x < 0.0 || x > 1.0; }

// The slot's value (scale and bias applied) at primvar uv `st`.
vec4 sample_slot(int k, vec2 st) {
    vec2 uv = vec2(dot(u_tex_uv_rows[2 * k], vec3(st, 1.0)),
                   dot(u_tex_uv_rows[2 * k + 1], vec3(st, 1.0)));
    ivec2 mode = u_tex_wrap[k];
    vec2 dx = dFdx(uv), dy = dFdy(uv);
    vec2 w = vec2(wrap_coord(uv.x, mode.x), wrap_coord(uv.y, mode.y));
    vec4 texel = textureGrad(u_tex[k], w, dx, dy);
    if ((mode.x == WRAP_BLACK && outside_unit(uv.x)) || (mode.y == WRAP_BLACK && outside_unit(uv.y)))
        texel = vec4(0.0);
    return texel * u_tex_scale[k] + u_tex_bias[k];
}

float sample_slot_scalar(int k, vec2 st) {
    vec4 v = sample_slot(k, st);
    int c = u_tex_channel[k];
    return c == CHANNEL_RGB ? v.r : v[c];
}

// Tangent-space normal map → world normal with a screen-space cotangent frame
// (no tangent attribute needed; Schüler 2013).
vec3 perturb_normal(vec3 n, vec3 world_pos, vec2 uv, vec3 ts_normal) {
    vec3 dp1 = dFdx(world_pos), dp2 = dFdy(world_pos);
    vec2 duv1 = dFdx(uv), duv2 = dFdy(uv);
    vec3 dp2perp = cross(dp2, n), dp1perp = cross(n, dp1);
    vec3 t = dp2perp * duv1.x + dp1perp * duv2.x;
    vec3 b = dp2perp * duv1.y + dp1perp * duv2.y;
    float scale = max(dot(t, t), dot(b, b));
    if (scale <= 0.0) return n;
    float inv = inversesqrt(scale);
    return normalize(mat3(t * inv, b * inv, n) * ts_normal);
}
#endif
