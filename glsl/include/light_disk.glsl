// DiskLight: radius r in its XY plane, emitting L = u_light_power / (its polygon's area)
// along its −Z (u_light_axis) from one side: the unoccluded irradiance of the disk as a
// DISK_EDGES-gon (polygon_sample), far away J·cos/r²; shaped by ShapingAPI's cone at its
// centre (numpy twin: delegate/lighting/kinds.py).
#define DISK_EDGES 16
LightSample light_sample_disk(int i, vec3 x) {
    vec3 ex = u_light_shape[i].xyz;
    float r = u_light_shape[i].w;
    vec3 ey = normalize(cross(-u_light_axis[i], ex)) * r;
    vec3 c = u_light_pos[i] - x;
    vec3 f = vec3(0.0);
    vec3 prev = normalize(c + ex);
    for (int k = 1; k <= DISK_EDGES; ++k) {
        float a = 6.2831853 * float(k) / float(DISK_EDGES);
        vec3 next = normalize(c + ex * cos(a) + ey * sin(a));
        f += polygon_edge(prev, next);
        prev = next;
    }
    float area = 0.5 * float(DISK_EDGES) * r * r * sin(6.2831853 / float(DISK_EDGES));
    return polygon_sample(i, x, dot(f, c) < 0.0 ? -f : f, area);
}
