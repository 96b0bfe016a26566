// SphereLight: radiant intensity u_light_power (W/sr) from u_light_pos, falling off as
// 1/r², shaped by ShapingAPI's cone about the emission axis (numpy twin:
// delegate/lighting/kinds.py).
LightSample light_sample_sphere(int i, vec3 x) {
    LightSample s;
    vec3 v = u_light_pos[i] - x;
    float r2 = max(dot(v, v), 1e-20);
    s.to_light = v * inversesqrt(r2);
    float cos_emit = dot(-s.to_light, u_light_axis[i]);
    s.irradiance = u_light_power[i] * light_cone_factor(i, cos_emit) / r2;
    return s;
}
