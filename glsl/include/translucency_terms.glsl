// Every per-light translucency term the forward pass can use (a registry entry in
// delegate/translucency/terms.py names the file and the function). The pass
// defines TRANSLUCENCY_TERM to the selected function:
//   vec3 TRANSLUCENCY_TERM(int light, SurfacePoint sp, vec3 to_light, float thickness)
#ifndef HDJADE_TRANSLUCENCY_TERMS_GLSL
#define HDJADE_TRANSLUCENCY_TERMS_GLSL
#include "include/translucency_banterle.glsl"
#include "include/translucency_transmission.glsl"
#endif
