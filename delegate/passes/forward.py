"""Forward pass: the camera view (or one tile of it) into the attachments the requested
AOVs need (``delegate/render/aovs.py``: colour always; direct, translucency, normal and
aux = thickness/depth/primId/coverage on request) at ``pixel_samples``² supersampling.
The resolve pass (``passes/resolve.py``) filters them down to pixels on the GPU.

Supersampled attachments are float32 whatever the output: averaging half samples would
round before the box filter, and RGBA16F targets measured slower on llvmpipe (404 vs
362 ms for a 512² default bunny frame: the conversion on every write). The resolved
targets, the readback and the Frame are half for a half output (``passes/resolve.py``). Every light is shaded in one pass
(``glsl/include/light_loop.glsl``); the per-light translucency term is chosen from the
registry in ``translucency/terms.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from ..frame import attachments_for, glsl_defines
from ..gl.bindings import SH_BLOCK_BYTES, Ubo
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..shading.attenuation import mode_id as attenuation_mode_id
from ..shading.materials import material_uniforms as pack_material
from ..shading.optics import mode_id as refraction_mode_id
from ..snapshot import Projection
from ..translucency.terms import term_defines, term_for
from ..translucency.tiers import TIERS
from .deferred import GBUFFER_BYTES_PER_SAMPLE, DeferredShading
from .textures import TextureCache, fit_arrays

# shading=auto lights a one-light shadowed frame deferred from this many samples per tile
AUTO_DEFERRED_SAMPLES = 512 * 512


@dataclass(frozen=True)
class ForwardInputs:
    """Everything the forward pass reads from the frame's earlier passes: the light layout,
    the shadow atlas, the capture (None without one), the glow gathered at vertices, the
    SH buffers and each translucent prim's plan."""
    layout: object
    shadows: object
    capture: object = None
    glow: object = None
    sh: object = None
    plans: dict = field(default_factory=dict)
    rsm: object = None             # the lights' reflective shadow maps (passes/rsm.py)

    def tier(self, prim_path: str):
        plan = self.plans.get(prim_path)
        return TIERS[plan.tier] if plan is not None else None

    def self_view(self, prim_path: str) -> float:
        plan = self.plans.get(prim_path)
        return plan.self_view if plan is not None else 0.0

    def route(self, draw) -> str:
        """How a draw is shaded: its tier's route (translucency/tiers.py); blended prims
        take the light loop unless their tier has a term of its own; a vertex-tier prim
        without gathered glow walks."""
        tier = self.tier(draw[0].prim_path)
        route = tier.route if tier is not None else "light_loop"
        if route == "vertex" and (_blended(draw) or self.glow is None
                                  or draw[0].prim_path not in self.glow):
            return "light_loop"
        return route


class ForwardPass:
    def __init__(self, param):
        self.param = param
        self.target = RenderTarget(param.ctx, (4,))
        self.deferred = DeferredShading(param)
        self.last_shading = "forward"
        self.attachments: tuple[str, ...] = ("color",)
        self._empty_sh = None
        self._textures = TextureCache(param)   # UsdUVTexture images, decoded once per file

    def layout(self, aovs) -> tuple[str, ...]:
        """Set the attachments for these AOVs (RGBA32F each, plus the depth buffer)."""
        self.attachments = attachments_for(aovs)
        self.target.set_layout((4,) * len(self.attachments))
        return self.attachments

    def bytes_per_sample(self) -> int:
        """Supersampled bytes per sample: the attachments, depth and (unless shading is
        forward) the G-buffer."""
        gbuffer = 0 if self.param.settings.shading == "forward" else GBUFFER_BYTES_PER_SAMPLE
        return self.target.bytes_per_texel() + gbuffer

    def run(self, draws, view, inputs: ForwardInputs, width: int, height: int):
        """``draws``: list of (GpuMesh, MaterialData|None, sh_buffer|None); ``view`` the
        (tile) view of ``width`` × ``height`` pixels. Leaves ``target`` filled: opaque
        prims lit forward or deferred (``shading``), blended ones forward on top; prims of
        the vertex and term routes forward with their own program."""
        s = self.param.settings.pixel_samples
        self.target.ensure(width * s, height * s)
        ctx = self.param.ctx
        layout = inputs.layout
        defines = self._defines(inputs)
        camera = _camera_uniforms(view)
        clip = {"u_clip_from_world": mat4_bytes(view.clip_from_world)}
        lighting = {**layout.uniforms(), **layout.ambient_uniforms(), **layout.loop_uniforms(),
                    **self._shading_uniforms(inputs), **camera}
        surface = {**layout.ambient_uniforms(), **camera, **clip}
        uniforms = {**lighting, **surface}
        programs = _Programs(self.param.programs, defines, uniforms, inputs)
        ordered = _blended_last(draws, view)
        routes = {id(d): inputs.route(d) for d in ordered}
        at_vertices = [d for d in ordered if routes[id(d)] == "vertex"]
        local = [d for d in ordered if routes[id(d)] == "term" and not _blended(d)]
        ordered = [d for d in ordered if _blended(d) or routes[id(d)] == "light_loop"]
        opaque = [d for d in ordered if not _blended(d)]
        deferred = self._deferred_for(opaque, layout)
        with self.param.timed_pass("forward"):
            inputs.shadows.bind()
            if deferred:
                self.deferred.run(self, opaque, surface, lighting, defines, inputs)
                ordered = ordered[len(opaque):]
            else:
                self.target.begin((0.0, 0.0, 0.0, 0.0), 1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            for mesh, material, sh_buffer in at_vertices:
                self.draw_mesh(programs.get("vertex", mesh), mesh, material, sh_buffer, inputs,
                               glow=inputs.glow.get(mesh.prim_path))
            for draw in local + ordered:
                mesh, material, sh_buffer = draw
                self.draw_mesh(programs.get(routes[id(draw)], mesh), mesh, material, sh_buffer,
                               inputs)
            ctx.disable(moderngl.CULL_FACE)
            ctx.disable(moderngl.BLEND)
            ctx.depth_mask = True
            self._textures.unbind()
        self.last_shading = "deferred" if deferred else "forward"

    def _deferred_for(self, opaque, layout) -> bool:
        """``shading=auto``: deferred for several lights, or a shadowed light on a large
        target (where lighting per sample beats lighting per triangle block: measured
        203 vs 242 ms for a 512² default bunny frame); forward for one unshadowed light
        (51 vs 62 ms: the G-buffer costs more than the light) and small frames (two
        programs fewer to load at start-up)."""
        mode = self.param.settings.shading
        if mode == "forward" or not opaque or not DeferredShading.fits(opaque, len(layout.lights)):
            return False
        w, h = self.target.size
        shadowed = any(t >= 0 for t in layout.first_tile)
        return mode == "deferred" or len(layout.lights) > 1 or \
            (shadowed and w * h >= AUTO_DEFERRED_SAMPLES)

    def material_uniforms(self, mesh, material, sh_buffer, inputs) -> dict:
        u = material_uniforms(mesh, material, sh_buffer, self.param.settings.translucency,
                              inputs.self_view(mesh.prim_path))
        u["u_receives_bounce"] = inputs.rsm is not None and mesh.prim_path in inputs.rsm.receivers
        return u

    def _defines(self, inputs) -> dict:
        st = self.param.settings
        layout = inputs.layout
        d = {"SH_ORDER": st.sh_order, **layout.light_defines(),
             "SHADOW_PCF_RADIUS": st.shadow_pcf, "PEELED_THICKNESS": int(st.peeled_thickness),
             "ATTENUATION_MODE": attenuation_mode_id(st.attenuation),
             "REFRACTION_MODE": refraction_mode_id(st.refraction), "EXIT_COSINE": int(st.exit_cosine),
             **glsl_defines(), **term_defines(term_for(self.param.settings))}
        if inputs.capture is not None:
            d.update(inputs.capture.defines(len(layout.lights), st.pixel_samples,
                                            st.tsm_single_scatter))
        if inputs.rsm is not None:
            d.update(inputs.rsm.defines(len(layout.lights)))
        d.update({f"LOC_{a.upper()}": i for i, a in enumerate(self.attachments) if i > 0})
        return d

    def _shading_uniforms(self, inputs) -> dict:
        """The light loop's settings and the capture's uniforms."""
        st = self.param.settings
        return {
            "u_shadow_bias_texels": st.shadow_bias_texels, "u_shadow_pcf": st.shadow_pcf,
            "u_attenuation_mode": attenuation_mode_id(st.attenuation),
            "u_refraction_mode": refraction_mode_id(st.refraction),
            "u_exit_cosine": st.exit_cosine,
            "u_peeled_thickness": st.peeled_thickness,
            # cube_texel "radiance": texels hold (1−F)·E·cos/π (see settings.py)
            "u_translucency_scale": st.translucency_scale
            * (1.0 / np.pi if st.cube_texel == "radiance" else 1.0),
            "u_translucency_artistic": st.translucency_scale,
            **(inputs.capture.uniforms() if inputs.capture is not None else {}),
            **(inputs.rsm.uniforms() if inputs.rsm is not None else {}),
        }

    def draw_mesh(self, prog, mesh, material, sh_buffer, inputs, extra=None, glow=None):
        """Bind the prim's uniforms, textures and raster state and draw it with ``prog``."""
        u = self.material_uniforms(mesh, material, sh_buffer, inputs)
        surf = material.surface if material is not None else None
        data = mesh.data
        # textures, masked and blended opacity (blended: premultiplied over, no depth write)
        blended = surf is not None and surf.blended
        u.update(fit_arrays(prog, self._textures.bind(surf)), u_blended=blended,
                 u_opacity_threshold=surf.opacity_threshold if surf is not None else 0.0,
                 **(extra or {}))
        set_uniforms(prog, u)
        (sh_buffer or self.empty_sh_buffer()).bind_to_uniform_block(Ubo.SH_COEFFICIENTS)
        ctx = self.param.ctx
        if blended:
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        else:
            ctx.disable(moderngl.BLEND)
        ctx.depth_mask = not blended
        if data.double_sided:
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = "back"
            ctx.front_face = "cw" if np.linalg.det(data.world_from_object[:3, :3]) < 0 else "ccw"
        mesh.draw(prog, glow=glow or ())
        ctx.front_face = "ccw"

    def unbind_textures(self):
        self._textures.unbind()

    def empty_sh_buffer(self):
        if self._empty_sh is None:
            self._empty_sh = self.param.ctx.buffer(reserve=SH_BLOCK_BYTES)
        return self._empty_sh

    def release(self):
        self.deferred.release()
        self.target.release()
        self._textures.release()
        if self._empty_sh is not None:
            self._empty_sh.release()
            self._empty_sh = None


def _camera_uniforms(view) -> dict:
    """Where the eye is (include/surface_eval.glsl, deferred.frag)."""
    cam = view.camera
    eye = cam.world_from_camera[:3, 3]
    fwd = -cam.world_from_camera[:3, 2]
    return {"u_eye": tuple(eye), "u_view_dir": tuple(fwd / np.linalg.norm(fwd)),
            "u_orthographic": cam.projection == Projection.ORTHOGRAPHIC}


def material_uniforms(mesh, material, sh_buffer, translucency: bool = True,
                      self_view: float = 0.0) -> dict:
    """The drawn prim's surface and JadeTranslucent uniforms (``include/surface_eval.glsl``,
    ``translucent_material.glsl``); the deferred prim table is built from the same values.
    ``translucency`` off: no light crosses the prim (the domes' far-side share too)."""
    trans = material.translucent if material is not None else None
    u = {"u_prim_id": float(mesh.prim_id), "u_double_sided": mesh.data.double_sided,
         **pack_material(material)}
    u["u_translucent"] = trans is not None and sh_buffer is not None
    u["u_mean_chord"] = mesh.mean_chord() if u["u_medium_surface"] and translucency else 0.0
    u["u_self_view"] = float(self_view) if trans is not None else 0.0
    return u


class _Programs:
    """The forward programs of one frame by route (compiled, their uniforms set, on first
    use): ``light_loop`` the default program; ``vertex`` the one reading the vertex glow
    (TSM_VERTEX_GLOW: the capture's slot count); ``term`` a tier's own term for every
    light, no light served by the capture."""

    def __init__(self, cache, defines, uniforms, inputs):
        self._cache, self._defines, self._uniforms = cache, defines, uniforms
        self._inputs = inputs
        self._made: dict = {}

    def get(self, route: str, mesh):
        key = (route, self._term(route, mesh))
        prog = self._made.get(key)
        if prog is None:
            prog = self._cache.program("forward.vert", "forward.frag", self._variant(*key))
            set_uniforms(prog, self._uniforms)
            self._made[key] = prog
        return prog

    def _term(self, route: str, mesh) -> str | None:
        return self._inputs.tier(mesh.prim_path).term if route == "term" else None

    def _variant(self, route: str, term: str | None) -> dict:
        d = dict(self._defines)
        if route == "vertex":
            d["TSM_VERTEX_GLOW"] = self._inputs.glow.read_slots
        elif route == "term":
            d.update(term_defines(term))
            for k in range(max(len(self._inputs.layout.lights), 1)):
                d[f"LIGHT{k}_TSM"] = -1
        return d


def _blended(draw) -> bool:
    return draw[1] is not None and draw[1].surface.blended


def _blended_last(draws, view):
    """Opaque draws first (as given), then blended ones back to front by box centre."""
    eye = view.camera.world_from_camera[:3, 3]
    def distance(draw):
        lo, hi = draw[0].data.world_bounds()
        return -float(np.linalg.norm((lo + hi) / 2.0 - eye))
    blended = [d for d in draws if d[1] is not None and d[1].surface.blended]
    return [d for d in draws if not (d[1] is not None and d[1].surface.blended)] + \
        sorted(blended, key=distance)
