// The forward attachments (colour at location 0; LOC_* place the requested others) and
// what a shaded sample writes to them, generated from the AOV table (delegate/frame.py);
// forward.frag and deferred.frag share it.
#ifndef HDJADE_FORWARD_OUTPUTS_GLSL
#define HDJADE_FORWARD_OUTPUTS_GLSL
#include "include/light_loop.glsl"
#include "generated/aov_outputs.glsl"

// ``blended``: only the colour accumulates (the AOV targets get 0 under "over" blending).
void write_outputs(LightTotals t, vec3 n, float alpha, float depth, float prim_id, bool blended) {
    write_aovs(t, n, alpha, depth, prim_id, blended);
}

#endif
