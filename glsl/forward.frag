#version 430
// Forward shading: direct light (Lambert + GGX, shadow-mapped) plus, for JadeTranslucent
// prims, a per-light translucency term (include/translucency_terms.glsl), all lights in
// one pass (include/light_loop.glsl). The deferred path (gbuffer.frag + deferred.frag)
// runs the same surface and light-loop code; blended surfaces always come here.
//
// Outputs follow the requested AOVs: colour is always at location 0; LOC_DIRECT,
// LOC_TRANSLUCENCY, LOC_NORMAL and LOC_AUX (defines set by passes/forward.py) place
// the others, and an attachment nobody asked for is neither declared nor written.
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/surface_eval.glsl"
#include "include/light_loop.glsl"
#include "include/forward_outputs.glsl"

void main() {
    float alpha;
    vec3 direct_start;
    SurfacePoint sp = evaluate_surface(alpha, direct_start);
    LightTotals t = shade_lights(sp, direct_start);
    // blended opacity is premultiplied "over": alpha 0 leaves the AOV targets as they are
    write_outputs(t, sp.n, alpha, gl_FragCoord.z, u_prim_id, u_blended);
}
