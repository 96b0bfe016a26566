// CylinderLight: a line of CYLINDER_POINTS points along u_light_axis (its X axis × half its
// length) through u_light_pos, each of radiant intensity u_light_power / N · sin θ (θ from
// the axis: the side it presents) and 1/r². to_light is the points' weighted mean
// direction Σw·d/|Σw·d| and the irradiance |Σw·d|·J/N, so n·to_light·E is their unclamped
// sum exactly (numpy twin: delegate/lighting/kinds.py).
#define CYLINDER_POINTS 8
LightSample light_sample_cylinder(int i, vec3 x) {
    vec3 half_axis = u_light_axis[i];
    vec3 axis = half_axis / max(length(half_axis), 1e-30);
    vec3 total = vec3(0.0);
    for (int j = 0; j < CYLINDER_POINTS; ++j) {
        float t = (float(j) + 0.5) / float(CYLINDER_POINTS) * 2.0 - 1.0;
        vec3 v = u_light_pos[i] + half_axis * t - x;
        float r2 = max(dot(v, v), 1e-20);
        vec3 d = v * inversesqrt(r2);
        total += d * (length(cross(d, axis)) / r2);
    }
    float norm = length(total);
    LightSample s;
    s.to_light = norm > 0.0 ? total / norm : vec3(0.0);
    s.irradiance = u_light_power[i] * (norm / float(CYLINDER_POINTS));
    return s;
}
