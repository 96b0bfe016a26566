// The forward attachments (colour at location 0; LOC_* place the requested others) and
// what a shaded sample writes to them; forward.frag and deferred.frag share it.
#ifndef HDJADE_FORWARD_OUTPUTS_GLSL
#define HDJADE_FORWARD_OUTPUTS_GLSL
#include "include/light_loop.glsl"

layout(location = 0) out vec4 out_color;         // premultiplied RGBA
#ifdef LOC_DIRECT
layout(location = LOC_DIRECT) out vec4 out_direct;
#endif
#ifdef LOC_TRANSLUCENCY
layout(location = LOC_TRANSLUCENCY) out vec4 out_translucency;
#endif
#ifdef LOC_NORMAL
layout(location = LOC_NORMAL) out vec4 out_normal;
#endif
#ifdef LOC_AUX
layout(location = LOC_AUX) out vec4 out_aux;     // AUX_*: thickness, depth, primId, coverage
#endif

// ``blended``: only the colour accumulates (the AOV targets get 0 under "over" blending).
void write_outputs(LightTotals t, vec3 n, float alpha, float depth, float prim_id, bool blended) {
    out_color = vec4((t.direct + t.trans) * alpha, alpha);
#ifdef LOC_DIRECT
    out_direct = blended ? vec4(0.0) : vec4(t.direct, 1.0);
#endif
#ifdef LOC_TRANSLUCENCY
    out_translucency = blended ? vec4(0.0) : vec4(t.trans, 1.0);
#endif
#ifdef LOC_NORMAL
    out_normal = blended ? vec4(0.0) : vec4(n, 1.0);
#endif
#ifdef LOC_AUX
    out_aux = blended ? vec4(0.0) : vec4(t.thickness, depth, prim_id, 1.0);
#endif
}

#endif
