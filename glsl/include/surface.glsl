// The shaded point of the forward pass: what every per-light term reads.
#ifndef HDJADE_SURFACE_GLSL
#define HDJADE_SURFACE_GLSL

struct SurfacePoint {
    vec3 x;               // world position
    vec3 n;               // unit shading normal, facing the viewer when double-sided
    vec3 v;               // unit direction towards the eye
    vec3 diffuse_albedo;  // Lambert albedo of the direct term
    vec3 f0;              // specular reflectance at normal incidence
    float roughness;
};

#endif
