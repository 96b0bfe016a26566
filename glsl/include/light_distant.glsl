// DistantLight (and the camera headlight): irradiance u_light_power along u_light_axis,
// the unit vector towards the light (delegate/lighting/kinds.py: numpy twin).
LightSample light_sample_distant(int i, vec3 x) {
    LightSample s;
    s.to_light = u_light_axis[i];
    s.irradiance = u_light_power[i];
    return s;
}
