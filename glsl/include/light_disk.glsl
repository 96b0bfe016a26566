// DiskLight: radiant intensity u_light_power (W/sr) along its −Z (u_light_axis), a
// Lambertian lobe max(cos, 0), 1/r² from its centre, shaped by ShapingAPI's cone
// (numpy twin: delegate/lighting/kinds.py).
LightSample light_sample_disk(int i, vec3 x) {
    LightSample s;
    vec3 v = u_light_pos[i] - x;
    float r2 = max(dot(v, v), 1e-20);
    s.to_light = v * inversesqrt(r2);
    float cos_emit = dot(-s.to_light, u_light_axis[i]);
    s.irradiance = u_light_power[i] * (max(cos_emit, 0.0) * light_cone_factor(i, cos_emit)) / r2;
    return s;
}
