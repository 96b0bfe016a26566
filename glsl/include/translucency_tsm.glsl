// The `tsm` translucency term: translucent shadow maps (Dachsbacher & Stamminger,
// "Translucent Shadow Maps", EGSR 2003) filtered with a diffusion kernel whose boundary
// is the exit point's own tangent plane. Numpy twin: delegate/shading/tsm.py.
//
// Capture (passes/tsm_capture.py, tsm_capture.frag): per distant light, the translucent
// prims seen from the light into an atlas tile of TSM_SIZE² texels: flux Φ entering each
// texel (E·texel area·visibility, rgb) and its entry metric; Φ-weighted entry position;
// the chord to the nearest back face. Box mip levels of flux and weighted position give,
// per coarse texel, the flux it holds (mean × 4^l) at its flux-weighted centroid.
//
// Gather at the exit point x_o (normal n_o): at each level l up to u_tsm_levels, the 3×3
// texels around the texel x_o's projection falls in, each weighted by the share of its
// area the finer levels did not visit (9 taps a level; the union reaches ≥ 2^l texels):
// each tap's flux meets the kernel
//   K = α′/(4π) · [d⊥ (1 + σ_tr R₁) e^(−σ_tr R₁)/R₁³ + (d⊥ + 2z_b)(1 + σ_tr R₂) e^(−σ_tr R₂)/R₂³]
// of a diffusion source z_r = 1/σ_t′ beyond the entry point along the light, imaged across
// the exit's extrapolated tangent plane (z_b = 2/(3σ_t′), index-matched): d⊥ the source's
// depth below that plane, R₁ its distance, R₂ its image's. On one plane this is Jensen et
// al.'s dipole (2001); through a thick slab it is the slab's transmission (the entry-side
// dipole evaluated at the entry-to-exit distance under-counts it by ≈ d/(z_r + z_b)).
// The exit radiance is M/π (Lambertian exit). Lit points keep the surface term; the glow
// fades in where the surface term fades out (TSM_LIT_COSINE), so nothing is counted twice.
// The same walk gathers the light the lit entries reflect as one-bounce interreflection
// (Lambertian emitters at the texels' mean normals, no visibility).
#ifndef HDJADE_TRANSLUCENCY_TSM_GLSL
#define HDJADE_TRANSLUCENCY_TSM_GLSL
#include "include/common.glsl"
#include "include/medium.glsl"
#include "include/surface.glsl"
#include "include/tsm_origin.glsl"

#ifndef TSM_SIZE
#define TSM_SIZE 256
#endif
// TSM_BLOCK (block side in texels at every level: 3×3 taps) and MAX_TSM_LIGHTS come from
// the binding table (delegate/gl/bindings.py)
#define TSM_SS_SAMPLES 4                   // single-scattering samples along the view ray
#define TSM_SS_REACH 3.5                   // ... over this many of the clearest channel's free paths
#define TSM_SS_FIRST 0.5                   // ... the first bin this many of the densest's
#define TSM_BLOCK_TAPS (TSM_BLOCK * TSM_BLOCK)
#ifndef TSM_INTERLEAVE
#define TSM_INTERLEAVE 1                   // 1: every sample walks the whole block; 4: taps k ≡ subset (mod 4)
#endif
#define TSM_TAPS_PER_SAMPLE ((TSM_BLOCK_TAPS + TSM_INTERLEAVE - 1) / TSM_INTERLEAVE)
const float TSM_LIT_COSINE = 0.15;         // n·L over which the glow hands over to the surface term
// the one-bounce walk starts at this level: the finer texels lie on the receiver's own
// surface patch (cos ≈ 0 both ends) and add nothing
#define TSM_FIRST_BOUNCE_LEVEL 2

layout(binding = UNIT_TSM_FLUX) uniform sampler2D u_tsm_flux;              // atlas, mipmapped: Φ rgb, entry metric
layout(binding = UNIT_TSM_POSITION) uniform sampler2D u_tsm_position;          // atlas, mipmapped: w·x_entry, w (w = mean Φ)
layout(binding = UNIT_TSM_BACK_METRIC) uniform sampler2D u_tsm_back_metric;       // atlas: metric of the nearest back face (world)
layout(binding = UNIT_TSM_REFLECTED) uniform sampler2D u_tsm_reflected;         // atlas, mipmapped: power the entry reflects (rgb)
layout(binding = UNIT_TSM_NORMAL) uniform sampler2D u_tsm_normal;            // atlas, mipmapped: w·n
uniform mat4 u_tsm_clip_from_world[MAX_TSM_LIGHTS];
uniform vec4 u_tsm_origin[MAX_TSM_LIGHTS]; // (to-light, 0) directional, (position, 1) local
uniform int u_light_tsm_slot[MAX_LIGHTS];  // each light's slot (-1: none; a dome's samples)
uniform float u_tsm_texel[MAX_TSM_LIGHTS]; // world units per level-0 texel
uniform vec3 u_tsm_axis_u[MAX_TSM_LIGHTS]; // world step of one level-0 texel along u
uniform vec3 u_tsm_axis_v[MAX_TSM_LIGHTS]; // ... along v
uniform int u_tsm_levels;                  // mip levels the gather visits (≥ 1)

// Diffusion kernel (1/world unit²) per channel: flux entering at x_i along −to_light,
// exiting at x_o through the plane of normal n_o.
// One source pair: the flux through the exit plane (normal n_o) from a unit source whose
// depth below the plane is dp (≥ 0) at squared distance r1s, imaged across the plane's
// extrapolation 2z_b away (zb2).
vec3 tsm_pair(vec3 dp, vec3 r1s, vec3 zb2, vec3 tr) {
    vec3 i1 = inversesqrt(r1s);                    // 1/R, R = R·(1/R)²·R: no division
    vec3 r1 = r1s * i1;
    vec3 r2s = r1s + zb2 * (2.0 * dp + zb2);
    vec3 i2 = inversesqrt(r2s);
    vec3 r2 = r2s * i2;
    return dp * (1.0 + tr * r1) * exp(-tr * r1) * (i1 * i1 * i1)
         + (dp + zb2) * (1.0 + tr * r2) * exp(-tr * r2) * (i2 * i2 * i2);
}

// Diffusion kernel (1/world unit²) per channel: flux entering at x_i along −to_light,
// exiting at x_o through the plane of normal n_o. The source z_r deep along the light and
// its negative image beyond the entry (z_r + 2z_b out along the light), each imaged across
// the exit plane; the entry image counts only where it lies behind the exit plane (on
// one plane it is the exit's own image, already counted).
// Per exit point: the medium's constants of the kernel (hoisted out of the walk).
struct TsmExit {
    vec3 xo, no, to_light;
    vec3 zr, zb2, zv, tr, alpha, floor2;
    float c;                       // L·n_o
};

TsmExit tsm_exit(vec3 xo, vec3 no, vec3 to_light, vec3 sigma_s, vec3 sigma_a) {
    TsmExit e;
    vec3 st = max(sigma_s + sigma_a, vec3(1e-12));
    e.xo = xo; e.no = no; e.to_light = to_light;
    e.zr = MEDIUM_SOURCE_DEPTH / st;
    e.zb2 = 2.0 * MEDIUM_EXTRAPOLATION / st;
    e.zv = e.zr + e.zb2;
    e.tr = sqrt(3.0 * sigma_a * st);
    e.alpha = sigma_s / st * (0.25 * INV_PI);
    e.floor2 = e.zr * e.zr * 0.25;
    e.c = dot(to_light, no);
    return e;
}

vec3 tsm_kernel_at(TsmExit e, vec3 xi) {
    vec3 dx = e.xo - xi;
    float dn = dot(dx, e.no), dl = dot(dx, e.to_light), r2 = dot(dx, dx);
    // real source s = x_i − L z_r: x_o − s = dx + L z_r
    vec3 dp = max(dn + e.zr * e.c, vec3(0.0));
    vec3 k = tsm_pair(dp, max(r2 + 2.0 * e.zr * dl + e.zr * e.zr, e.floor2), e.zb2, e.tr);
    // entry image v = x_i + L (z_r + 2z_b): x_o − v = dx − L zv
    vec3 dv = dn - e.zv * e.c;
    if (any(greaterThan(dv, vec3(0.0)))) {    // the entry image lies behind the exit plane
        vec3 wv = clamp(dv / e.zv, 0.0, 1.0);
        k -= wv * tsm_pair(max(dv, vec3(0.0)), max(r2 - 2.0 * e.zv * dl + e.zv * e.zv, e.floor2),
                           e.zb2, e.tr);
    }
    return e.alpha * max(k, vec3(0.0));
}

// Diffusion kernel (1/world unit²) per channel: flux entering at x_i along −to_light,
// exiting at x_o through the plane of normal n_o. The source z_r deep along the light and
// its negative image beyond the entry (z_r + 2z_b out along the light), each imaged across
// the exit plane; the entry image counts only where it lies behind the exit plane (on
// one plane it is the exit's own image, already counted).
vec3 tsm_kernel(vec3 xo, vec3 no, vec3 xi, vec3 to_light, vec3 sigma_s, vec3 sigma_a) {
    return tsm_kernel_at(tsm_exit(xo, no, to_light, sigma_s, sigma_a), xi);
}

// uv of x in light slot's capture tile, in level-0 texels of the tile
vec2 tsm_texel(int slot, vec3 x) {
    vec4 clip = u_tsm_clip_from_world[slot] * vec4(x, 1.0);
    return (clip.xy / clip.w * 0.5 + 0.5) * float(TSM_SIZE);
}

// Irradiance (per world area) at x (normal n) from an emitter of power P at x_i with
// (mean) normal n_i, both Lambertian: P·cos_e·cos_r/(π d²), d² floored at ``floor2``.
vec3 tsm_bounce(vec3 x, vec3 n, vec3 xi, vec3 ni, vec3 power, float floor2) {
    vec3 d = x - xi;
    float d2 = max(dot(d, d), floor2);
    float c = max(dot(ni, d), 0.0) * max(-dot(n, d), 0.0);
    return power * (c * INV_PI / (d2 * d2));
}

// Every bounce after the first, closed as a geometric series: of the light a surface
// sends back out (its albedo ρ under diffuse light, subsurface re-emission included), the
// share F of its outward hemisphere that sees the prim lands on it again, so the one
// bounce B becomes B·Σ(ρF)ⁿ = B/(1 − ρF). F: the prim's area-weighted mean (geometry/
// measure.py self_view; 0 on a convex prim). Numpy twin: shading/tsm.py
// interreflection_closure.
#define TSM_MAX_RHO_F 0.95                 // ρF → 1 only inside a closed cavity: ≤ 20 bounces
vec3 tsm_interreflection_closure(vec3 rho, float self_view) {
    return 1.0 / (1.0 - min(rho * clamp(self_view, 0.0, 1.0), vec3(TSM_MAX_RHO_F)));
}

// Exitance M (flux per world area) at x_o from every entry of the slot's capture, and
// the irradiance ``bounce`` of the light the lit surfaces reflect (one bounce, no
// visibility: emitters behind the receiver's tangent plane or facing away give 0).
// ``subset`` (0..3) with TSM_INTERLEAVE 4: this sample visits the block's taps k ≡ subset
// (mod 4) with weight 4; the pixel's 2×2 samples hold the four subsets, so the resolve's
// box filter sums the whole walk (pixelSamples even). subset −1: the whole block.
// ``p``: where the walk is centred (level-0 texels of the slot's tile): x_o's projection,
// or with interleaving the mean of its pixel's 2×2 samples' (all four walk one block).
vec3 tsm_gather(int slot, vec2 p, vec3 xo, vec3 no, vec3 to_light, vec3 sigma_s,
                vec3 sigma_a, int subset, bool glow, out vec3 bounce) {
    vec3 m = vec3(0.0);
    bounce = vec3(0.0);
    TsmExit e = tsm_exit(xo, no, to_light, sigma_s, sigma_a);
    float texel0 = u_tsm_texel[slot];
    vec2 covered_lo = vec2(0.0), covered_hi = vec2(0.0);  // finer levels' square, this level's texels
    for (int l = 0; l < u_tsm_levels; ++l) {
        int size = TSM_SIZE >> l;
        float scale = float(1 << (2 * l));            // texels of level 0 per texel
        float floor2 = texel0 * texel0 * scale;
        vec2 pl = p / float(1 << l);
        ivec2 c = ivec2(floor(pl));                   // the texel x_o falls in
        ivec2 origin = ivec2(slot * size, 0);
        int taps = (TSM_INTERLEAVE == 1 || subset < 0) ? TSM_BLOCK_TAPS : TSM_TAPS_PER_SAMPLE;
        for (int j = 0; j < taps; ++j) {
            {
                int k = (TSM_INTERLEAVE == 1 || subset < 0) ? j : subset + TSM_INTERLEAVE * j;
                if (k >= TSM_BLOCK_TAPS) continue;
                ivec2 t = c + ivec2(k % TSM_BLOCK, k / TSM_BLOCK) - 1;
                if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, ivec2(size))))
                    continue;
                // the share of this texel the finer levels did not visit, and where that
                // share lies: the centroid of the uncovered part (flux taken uniform
                // within the texel), so flux handed between levels stays in place
                vec2 lo = max(vec2(t), covered_lo), hi = min(vec2(t + 1), covered_hi);
                vec2 overlap = max(hi - lo, vec2(0.0));
                float covered = l > 0 ? overlap.x * overlap.y : 0.0;
                float keep = 1.0 - covered;
                vec4 w = texelFetch(u_tsm_position, origin + t, l);
                if (!(w.w > 0.0) || !(keep > 1e-6)) continue;
                vec2 centre = vec2(t) + 0.5;
                vec2 shift = covered > 0.0 ? (centre - covered * (lo + hi) * 0.5) / keep - centre
                                           : vec2(0.0);
                shift *= float(1 << l);
                vec3 xi = w.xyz / w.w + shift.x * u_tsm_axis_u[slot] + shift.y * u_tsm_axis_v[slot];
                keep *= (subset < 0) ? 1.0 : float(TSM_INTERLEAVE);
                vec3 phi = texelFetch(u_tsm_flux, origin + t, l).rgb * (scale * keep);
                if (glow) m += phi * tsm_kernel_at(e, xi);
#ifndef TSM_NO_BOUNCE
                if (l < TSM_FIRST_BOUNCE_LEVEL) continue;
                vec3 ni = texelFetch(u_tsm_normal, origin + t, l).xyz / w.w;
                vec3 power = texelFetch(u_tsm_reflected, origin + t, l).rgb * (scale * keep);
                bounce += tsm_bounce(xo, no, xi, ni, power, floor2);
#endif
            }
        }
        covered_lo = vec2(c - 1) * 0.5;
        covered_hi = vec2(c + TSM_BLOCK - 1) * 0.5;
    }
    return m;
}

// The first segment of matter along the light through x's texel: (entry metric, metric
// of the nearest back face, 1 if light entered there else 0).
vec3 tsm_segment(int slot, vec3 x) {
    vec2 p = tsm_texel(slot, x);
    if (any(lessThan(p, vec2(0.0))) || any(greaterThanEqual(p, vec2(TSM_SIZE))))
        return vec3(0.0);
    ivec2 t = ivec2(slot * TSM_SIZE, 0) + ivec2(floor(p));
    vec4 front = texelFetch(u_tsm_flux, t, 0);
    float back = texelFetch(u_tsm_back_metric, t, 0).r;
    return vec3(front.a, back, front.r + front.g + front.b > 0.0 ? 1.0 : 0.0);
}

// The chord through matter from x's entry point along the light (world units; 1e30 where
// no light entered: no chord to shorten)
float tsm_chord(int slot, vec3 x) {
    vec3 seg = tsm_segment(slot, x);
    return seg.z > 0.5 ? max(seg.y - seg.x, 0.0) : 1e30;
}

// The light's path through matter to y (world units) when y lies in the first segment of
// matter along the light (between the captured entry and the nearest back face), else −1.
float tsm_depth_inside(int slot, vec3 y, vec3 to_light) {
    vec3 seg = tsm_segment(slot, y);
    float m = tsm_origin_metric(u_tsm_origin[slot], y);
    return (seg.z > 0.5 && m >= seg.x && m <= seg.y) ? m - seg.x : -1.0;
}

// The glow's share: 1 where the surface term is off, 0 where it is fully on (lit, past
// n·L = TSM_LIT_COSINE); ``lit`` the direct term's visibility.
float tsm_glow_share(float cos_l, float lit) {
    return 1.0 - lit * smoothstep(0.0, TSM_LIT_COSINE, cos_l);
}

// Whether x (its cosine to the light ``cos_l``) is an entry of the slot's capture: its
// texel's first surface lies at x's metric, within TSM_ENTRY_TEXELS texels along the slope.
const float TSM_ENTRY_TEXELS = 2.0;
float tsm_entered(int slot, vec3 x, float cos_l) {
    vec3 seg = tsm_segment(slot, x);
    if (!(seg.z > 0.5) || !(cos_l > 0.0)) return 0.0;
    float slope = sqrt(max(1.0 - cos_l * cos_l, 0.0)) / max(cos_l, 0.1);
    float tol = u_tsm_texel[slot] * TSM_ENTRY_TEXELS * (1.0 + slope);
    return abs(tsm_origin_metric(u_tsm_origin[slot], x) - seg.x) <= tol ? 1.0 : 0.0;
}

// A dome sample's glow share: the dome's SH term already holds the light that diffuses
// within each lit neighbourhood (the dome lights every side, so unlike one light's there is
// no terminator for the glow to carry light across), so its glow counts where the sample
// is hidden — behind the surface (fading in over TSM_DOME_FAR_COSINE) or not an entry of
// its capture (``lit``: tsm_entered).
const float TSM_DOME_FAR_COSINE = 0.3;
float tsm_dome_share(float cos_l, float lit) {
    return cos_l > 0.0 ? 1.0 - lit : smoothstep(0.0, TSM_DOME_FAR_COSINE, -cos_l);
}

// Single scattering toward the eye (Jensen et al. 2001, L⁽¹⁾, isotropic phase,
// index-matched): L = E·σ_s/(4π)·∫ e^(−σ_t(d_in(y) + s)) ds along the view ray inside,
// y = x − v·s, d_in(y) the light's path through matter to y: both from the capture, and
// y counts only inside the first segment of matter along the light there (a thin part's
// view ray leaves it). Midpoints of TSM_SS_SAMPLES bins over s ∈ [0, TSM_SS_REACH/σ_t,min]
// (where the clearest channel's e^(−σ_t s) has fallen to e^(−TSM_SS_REACH)), growing
// geometrically from TSM_SS_FIRST/σ_t,max so the most absorbed channel is resolved too.
// Weighted by the glow's share. Numpy twin: shading/tsm.py single_scatter.
vec3 tsm_single_scatter(int slot, SurfacePoint sp, vec3 to_light, vec3 irradiance, float lit) {
    vec3 st = sp.sigma_s + sp.sigma_a;
    float t_min = max(min(st.r, min(st.g, st.b)), 1e-12);
    float t_max = max(max(st.r, max(st.g, st.b)), t_min);
    float reach = TSM_SS_REACH / t_min;
    float first = min(TSM_SS_FIRST / t_max, reach / float(TSM_SS_SAMPLES));
    float q = pow(reach / first, 1.0 / float(TSM_SS_SAMPLES - 1));
    vec3 sum = vec3(0.0);
    float lo = 0.0, hi = first;
    for (int k = 0; k < TSM_SS_SAMPLES; ++k) {
        float depth = 0.5 * (lo + hi);
        float din = tsm_depth_inside(slot, sp.x - sp.v * depth, to_light);
        if (din >= 0.0)
            sum += exp(-st * (din + depth)) * (hi - lo);
        lo = hi;
        hi *= q;
    }
    return irradiance * sp.sigma_s * (0.25 * INV_PI) * sum
           * tsm_glow_share(dot(sp.n, to_light), lit);
}

// Share of the surface term a lit point keeps: the rest of its multiple scattering leaves
// through the far side (the glow there carries it).
vec3 tsm_surface_keep(int slot, SurfacePoint sp) {
    return medium_slab_factor(tsm_chord(slot, sp.x), sp.sigma_s, sp.sigma_a);
}

#ifndef TSM_NO_FRAGMENT
// Where the sample's walk is centred (xy) and whether it walks the whole block itself (z):
// its projection, or (TSM_INTERLEAVE 4) the mean of its 2×2 quad's — the four samples of
// a pixel (derivatives within the quad), so their four subsets partition one walk. A quad
// that does not lie on one smooth surface (a silhouette in the deferred pass, where a
// neighbour is background) walks per sample. Call in uniform control flow.
const float TSM_QUAD_MAX_TEXELS = 2.0;   // level-0 texels between quad neighbours
vec3 tsm_walk_centre(int slot, vec3 x) {
    vec2 p = tsm_texel(slot, x);
#if TSM_INTERLEAVE == 4
    vec2 q = vec2(ivec2(gl_FragCoord.xy) & 1);
    vec2 dx = dFdx(p), dy = dFdy(p);
    bool smooth_quad = all(lessThan(abs(vec4(dx, dy)), vec4(TSM_QUAD_MAX_TEXELS)));
    if (smooth_quad)
        return vec3(p + dx * (0.5 - q.x) + dy * (0.5 - q.y), 0.0);  // exact where p is affine
    return vec3(p, 1.0);
#else
    return vec3(p, 1.0);
#endif
}


// The exit radiance of a gathered M and bounce: the glow fades in where the surface term
// fades out; the bounced light, with every later bounce (tsm_interreflection_closure),
// meets the surface term's albedo along the view (reciprocity).
vec3 tsm_exit_radiance(SurfacePoint sp, vec3 m, vec3 bounce, float share) {
    vec3 albedo = medium_albedo_of(sp.sigma_s, sp.sigma_a);
    vec3 reflect_v = sp.medium_surface ? medium_directional_albedo(dot(sp.n, sp.v), albedo)
                                       : sp.diffuse_albedo;
    vec3 all_bounces = bounce * tsm_interreflection_closure(sp.diffuse_albedo, sp.self_view);
    // (the kernel's negative image can leave a walk a hair below zero: no exitance is)
    return max((m * share + all_bounces * reflect_v) * INV_PI, vec3(0.0));
}

// Outgoing radiance of one light's glow (its irradiance is in the capture's flux) plus the
// one-bounce interreflection it feeds; ``share`` = the glow's share there.
vec3 translucency_tsm_shared(int slot, SurfacePoint sp, vec3 to_light, float share,
                             vec3 centre) {
    vec3 bounce;
    ivec2 q = ivec2(gl_FragCoord.xy) & 1;          // the sample's place in its 2×2 block
    int subset = centre.z > 0.5 ? -1 : q.x + 2 * q.y;
    vec3 m = tsm_gather(slot, centre.xy, sp.x, sp.n, to_light, sp.sigma_s, sp.sigma_a,
                        subset, share > 0.0, bounce);
    return tsm_exit_radiance(sp, m, bounce, share);
}

// ``lit`` = the direct term's visibility.
vec3 translucency_tsm(int slot, SurfacePoint sp, vec3 to_light, float lit, vec3 centre) {
    return translucency_tsm_shared(slot, sp, to_light, tsm_glow_share(dot(sp.n, to_light), lit),
                                   centre);
}

#ifdef TSM_VERTEX_GLOW
// TSM_VERTEX_GLOW (the stage's lights' slots): their M was gathered at the vertices
// (tsm_vertex_glow.comp) and interpolated; the fragment only weighs it. Every slot's bounce
// and a dome's samples' glow come summed (v_tsm_bounce_all, v_tsm_dome): added once.
in vec3 v_tsm_glow[TSM_VERTEX_GLOW > 0 ? TSM_VERTEX_GLOW : 1];   // forward.vert
in vec3 v_tsm_bounce_all;
in vec3 v_tsm_dome;
in vec3 v_tsm_rsm;                          // the opaque surfaces' bounce (irradiance)
vec3 translucency_tsm_vertex(int slot, SurfacePoint sp, vec3 to_light, float lit) {
    return tsm_exit_radiance(sp, v_tsm_glow[slot], vec3(0.0),
                             tsm_glow_share(dot(sp.n, to_light), lit));
}

vec3 translucency_tsm_vertex_once(SurfacePoint sp) {
    return tsm_exit_radiance(sp, v_tsm_dome, v_tsm_bounce_all, 1.0);
}
#endif

#endif  // TSM_NO_FRAGMENT

#endif
