"""Deferred lighting for the opaque prims of the forward pass (setting ``shading``).

Why: on a software rasterizer a fragment shader runs per covered 4×4 block of each
triangle, so with sub-pixel triangles (a 69K-triangle bunny at 512² covers ~55K pixels)
the light loop runs once per *triangle*; lit once per *sample* it costs a fraction, and
each extra light with it. Pass 1 (``glsl/gbuffer.frag``) writes the forward pass's own
surface evaluation into five RGBA32F targets sharing the forward target's depth buffer;
pass 2 (``glsl/deferred.frag``) runs the same light loop over every sample and writes the
forward attachments; blended prims are drawn forward on top afterwards. The prim table
(a uniform block) carries what the loop reads per prim; the SH coefficients of every
translucent prim are copied into one uniform block.

Owned by the ForwardPass, freed by ``release()``.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..gl.bindings import GBUFFER_ATTACHMENTS, GBUFFER_UNITS, Ubo, Unit
from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms
from ..shading.sh import SH_COEFFICIENT_COUNT

GBUFFER_BYTES_PER_SAMPLE = GBUFFER_ATTACHMENTS * 16
MAX_DEFERRED_PRIMS = 1024                # 64-byte records: the whole 64 KiB block
SH_BLOCK_VEC4S = 4096                    # 64 KiB: all translucent prims' coefficients
PRIM_RECORD_FLOATS = 16


class DeferredShading:
    def __init__(self, param):
        self.param = param
        self._textures = RenderTarget(param.ctx, (4,) * GBUFFER_ATTACHMENTS, depth=False)
        self._fbo = None
        self._fbo_key = None
        self._table = param.ctx.buffer(reserve=MAX_DEFERRED_PRIMS * PRIM_RECORD_FLOATS * 4)
        self._sh = param.ctx.buffer(reserve=SH_BLOCK_VEC4S * 16)
        self._vaos: dict[int, moderngl.VertexArray] = {}

    @staticmethod
    def fits(opaque, light_count: int) -> bool:
        """Whether the prim table and the SH block hold this frame."""
        translucent = sum(1 for _, _, sh in opaque if sh is not None)
        per_prim = max(light_count, 1) * SH_COEFFICIENT_COUNT
        return len(opaque) <= MAX_DEFERRED_PRIMS and translucent * per_prim <= SH_BLOCK_VEC4S

    def run(self, forward, opaque, surface: dict, uniforms: dict, defines: dict, inputs):
        """G-buffer of ``opaque`` draws (``surface``: its view and ambient uniforms), then
        the lighting pass (``uniforms``) into ``forward.target``."""
        target = forward.target
        w, h = target.size
        self._textures.ensure(w, h)
        fbo = self._framebuffer(target)
        ctx = self.param.ctx
        programs = self.param.programs
        gprog = programs.program("forward.vert", "gbuffer.frag", defines)
        set_uniforms(gprog, surface)
        fbo.use()
        fbo.viewport = (0, 0, w, h)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        records, sh_base = [], 0
        per_prim = max(len(inputs.layout.lights), 1) * SH_COEFFICIENT_COUNT
        for slot, (mesh, material, sh_buffer) in enumerate(opaque):
            u = forward.material_uniforms(mesh, material, sh_buffer, inputs)
            base = 0
            if u["u_translucent"]:
                ctx.copy_buffer(self._sh, sh_buffer, per_prim * 16, 0, sh_base * 16)
                base, sh_base = sh_base, sh_base + per_prim
            records.append(_record(u, base))
            forward.draw_mesh(gprog, mesh, material, sh_buffer, inputs,
                              {"u_prim_slot": float(slot)})
        ctx.disable(moderngl.CULL_FACE)
        forward.unbind_textures()   # mipmapped samplers on the units would leave the
                                    # G-buffer textures incomplete (texelFetch → 0)
        if records:
            self._table.write(np.asarray(records, np.float32).tobytes())
        self._light(target, uniforms, defines)

    def _light(self, target, uniforms: dict, defines: dict):
        ctx = self.param.ctx
        prog = self.param.programs.program("fullscreen.vert", "deferred.frag", {
            **defines, "SH_BLOCK_VEC4S": SH_BLOCK_VEC4S,
            "MAX_DEFERRED_PRIMS": MAX_DEFERRED_PRIMS, "FULLSCREEN_Z": 1.0})
        for unit, tex in zip(GBUFFER_UNITS, self._textures.textures):
            tex.use(Unit[unit])
        set_uniforms(prog, uniforms)
        self._table.bind_to_uniform_block(Ubo.PRIM_TABLE)
        self._sh.bind_to_uniform_block(Ubo.SH_COEFFICIENTS)
        target.fbo.use()
        target.fbo.viewport = (0, 0, *target.size)
        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        target.fbo.depth_mask = False          # the clear leaves the opaque depth alone
        target.fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.depth_mask = False
        # the far-plane triangle passes GREATER only where a surface is nearer: empty
        # samples (and whole empty blocks) are never shaded
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = ">"
        vao = self._vaos.get(prog.glo)
        if vao is None:
            vao = self._vaos[prog.glo] = ctx.vertex_array(prog, [])
        vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        target.fbo.depth_mask = True
        ctx.depth_mask = True

    def _framebuffer(self, target) -> moderngl.Framebuffer:
        """The G-buffer textures with the forward target's depth buffer (blended prims
        drawn forward afterwards test against the opaque depth)."""
        key = (id(target.fbo), id(self._textures.fbo))
        if self._fbo is None or self._fbo_key != key:
            if self._fbo is not None:
                self._fbo.release()
            self._fbo = self.param.ctx.framebuffer(self._textures.textures, target.depth_buffer)
            self._fbo_key = key
        return self._fbo

    def release(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        if self._fbo is not None:
            from ..gl.context import park_framebuffer
            park_framebuffer(self.param.ctx)
            self._fbo.release()
            self._fbo = None
        self._textures.release()
        self._table.release()
        self._sh.release()


def _record(u: dict, sh_base: int) -> list[float]:
    """A PrimRecord (deferred.frag): σs, ior; σa, SH base; has_specular, translucent, id,
    medium surface; self-view F, receives the opaque surfaces' bounce."""
    sigma_s = u.get("u_sigma_s", (0.0, 0.0, 0.0))
    sigma_a = u.get("u_sigma_a", (0.0, 0.0, 0.0))
    return [*sigma_s, float(u["u_ior"]), *sigma_a, float(sh_base),
            float(u["u_has_specular"]), float(u["u_translucent"]), u["u_prim_id"],
            float(u.get("u_medium_surface", False)), float(u.get("u_self_view", 0.0)),
            float(u.get("u_receives_bounce", False)), 0.0, 0.0]
