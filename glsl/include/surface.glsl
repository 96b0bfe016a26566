// The shaded point: what every per-light term reads. The forward pass fills it from the
// drawn prim's uniforms (include/surface_eval.glsl); the deferred lighting pass from the
// G-buffer and the frame's prim table (deferred.frag).
#ifndef HDJADE_SURFACE_GLSL
#define HDJADE_SURFACE_GLSL

struct SurfacePoint {
    vec3 x;               // world position
    vec3 n;               // unit shading normal, facing the viewer when double-sided
    vec3 v;               // unit direction towards the eye
    vec3 diffuse_albedo;  // Lambert albedo of the direct term
    vec3 f0;              // specular reflectance at normal incidence
    float roughness;
    bool has_specular;    // false for the unbound fallback and translucent prims
    bool translucent;     // a JadeTranslucent prim whose translucency term runs
    bool medium_surface;  // its surface colour is the medium's (colorSource = medium)
    vec3 sigma_s;         // JadeTranslucent, 1/world unit
    vec3 sigma_a;         // 1/world unit
    float ior;            // relative index of refraction
    int sh_base;          // first SH coefficient of this prim (light-major, 9 per light)
    float self_view;      // the prim's mean self-view F (0: convex; the plan's measure)
    bool receives_bounce; // another opaque surface can light it (passes/rsm.py)
};

#endif
