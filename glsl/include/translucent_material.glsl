// JadeTranslucent inputs of the drawn prim (forward pass and G-buffer pass) and the
// frame-wide translucency settings every translucency term reads.
#ifndef HDJADE_TRANSLUCENT_MATERIAL_GLSL
#define HDJADE_TRANSLUCENT_MATERIAL_GLSL

uniform bool u_translucent;
uniform float u_ior;                // relative index of refraction (also UsdPreviewSurface's)
uniform vec3 u_sigma_s;             // 1/world unit
uniform vec3 u_sigma_a;             // 1/world unit
uniform float u_self_view;          // the prim's mean self-view F (0: convex)
uniform bool u_receives_bounce;     // another opaque surface can light it (passes/rsm.py)
uniform int u_attenuation_mode;
uniform int u_refraction_mode;
uniform float u_translucency_scale;
uniform float u_translucency_artistic;  // translucencyScale (no cube-texel convention)
uniform bool u_exit_cosine;         // weight by max(−n·L, 0): the entry cosine of a chord

// The pass defines these from the settings (the functions fold to the chosen mode);
// without them the uniforms choose at run time.
#ifndef ATTENUATION_MODE
#define ATTENUATION_MODE u_attenuation_mode
#endif
#ifndef REFRACTION_MODE
#define REFRACTION_MODE u_refraction_mode
#endif
#ifndef EXIT_COSINE
#define EXIT_COSINE u_exit_cosine
#endif

#endif
