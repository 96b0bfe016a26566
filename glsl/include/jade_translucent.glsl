// JadeTranslucent: the Sdr source asset named by delegate/usd/schema/jade_translucent.usda.
//
// This header only declares the node's interface so that the shader definition resolves to
// a real file. The translucency model itself (Banterle & Chalmers 2006: shadow map, cube
// accumulation, SH irradiance, refraction, thickness attenuation) lives in the translucency
// pass shaders. Units: sigma_s / sigma_a are per millimetre as authored; the delegate
// converts them to per scene unit with the stage's metersPerUnit before upload.
#ifndef JADE_TRANSLUCENT_GLSL
#define JADE_TRANSLUCENT_GLSL

struct JadeTranslucent {
    vec3 sigma_s;        // scattering coefficient, per scene unit
    vec3 sigma_a;        // absorption coefficient, per scene unit
    float ior;           // relative index of refraction (inside / outside)
    vec3 diffuse_color;  // surface albedo for the direct term
};

#endif
