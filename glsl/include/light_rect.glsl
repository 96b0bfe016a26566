// RectLight: width × height in its XY plane, emitting L = u_light_power / (w·h) along its
// −Z (u_light_axis) from one side: the exact unoccluded irradiance of the rectangle
// (polygon_sample, Lambert's formula), which far away is J·cos/r² with J = L·w·h; shaped
// by ShapingAPI's cone at its centre (numpy twin: delegate/lighting/kinds.py).
LightSample light_sample_rect(int i, vec3 x) {
    vec3 ex = u_light_shape[i].xyz;
    vec3 ey = normalize(cross(-u_light_axis[i], ex)) * u_light_shape[i].w;
    vec3 c = u_light_pos[i] - x;
    vec3 p0 = normalize(c - ex - ey), p1 = normalize(c + ex - ey);
    vec3 p2 = normalize(c + ex + ey), p3 = normalize(c - ex + ey);
    vec3 f = polygon_edge(p0, p1) + polygon_edge(p1, p2) + polygon_edge(p2, p3)
           + polygon_edge(p3, p0);
    return polygon_sample(i, x, dot(f, c) < 0.0 ? -f : f, 4.0 * length(ex) * u_light_shape[i].w);
}
