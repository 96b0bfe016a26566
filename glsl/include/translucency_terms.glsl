// Every per-light translucency term the forward pass can use, included from the term
// registry (delegate/translucency/terms.py: one entry names each file and function). The
// pass defines TRANSLUCENCY_TERM to the selected function:
//   vec3 TRANSLUCENCY_TERM(int light, SurfacePoint sp, vec3 to_light, float thickness)
#ifndef HDJADE_TRANSLUCENCY_TERMS_GLSL
#define HDJADE_TRANSLUCENCY_TERMS_GLSL
#include "generated/translucency_terms.glsl"
#endif
