"""Translucent shadow map capture (the ``tsm`` translucency model's one extra pass).

Per shadowed distant light (up to MAX_TSM_SLOTS), the frame's translucent prims are
drawn from the light into one tile of an atlas (``tsmSize``² texels per light, tiles side
by side so that every box mip level stays inside its tile): front faces write the flux
entering each texel and its Φ-weighted entry position (``glsl/tsm_capture.frag``), a
back-face draw the metric of the nearest exit; mip levels of the first two are box-filtered on
the GPU (``gl/mips.py``). The forward and deferred passes then gather from it
(``glsl/include/translucency_tsm.glsl``). Other light types keep the seed's SH term.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from ..geometry.camera_math import look_at
from ..gl.bindings import NO_BACK_FACE, Unit
from ..gl.mips import BoxMips
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..lighting.kinds import glsl_id, kind_of
from ..lighting.layout import MAX_LIGHTS, distant_clip, perspective_clip
from ..prims.batches import MergedMeshes
from ..shading.materials import medium_uniforms
from ..snapshot import LightType
from ..translucency.slots import MAX_TSM_SLOTS, tsm_lights

KERNEL_EXTENT = 7.0           # gather reach in diffusion lengths 1/σ_tr (e^-7 ≈ 1e-3)
MARGIN = 1.02                 # capture square around the prims' bounding sphere
CAPTURE_BIAS_TEXELS = 1.0     # shadow texels added to the capture's visibility bias


@dataclass
class TsmCapture:
    """The capture the gathers read: light index → slot, each slot's matrix, the levels;
    ``version`` counts the captures drawn (what depends on it keys on it)."""
    slots: dict
    clip_from_world: list
    levels: int
    size: int
    texel: float = 0.0          # world units per level-0 texel (every slot)
    axes: list = None           # per slot: world steps of one level-0 texel along u and v
    to_light: list = None       # per slot: the light's direction (world, unit)
    centre: np.ndarray = None   # the captured prims' bounding sphere (world)
    radius: float = 0.0
    version: int = 0
    origins: list = None        # per slot: (to-light, 0) directional, (position, 1) local
    texels: list = None         # per slot: world units per level-0 texel (at the prims)
    stage_slots: int = 0        # the first slots: the stage's lights (a dome's samples after)

    def uniforms(self) -> dict:
        mats = self.clip_from_world + [np.eye(4)] * (MAX_TSM_SLOTS - len(self.clip_from_world))
        pad = MAX_TSM_SLOTS - len(self.clip_from_world)
        texels = list(self.texels) if self.texels else [float(self.texel)] * len(mats)
        return {"u_tsm_levels": self.levels,
                "u_tsm_texel": [float(t) for t in texels[:len(self.clip_from_world)]]
                + [float(self.texel)] * pad,
                "u_tsm_origin": [tuple(float(x) for x in o) for o in self.origins]
                + [(0.0, 0.0, 1.0, 0.0)] * pad,
                "u_light_tsm_slot": [self.slots.get(i, -1) for i in range(MAX_LIGHTS)],
                "u_tsm_axis_u": [tuple(float(x) for x in a[0]) for a in self._axes()],
                "u_tsm_axis_v": [tuple(float(x) for x in a[1]) for a in self._axes()],
                "u_tsm_clip_from_world": np.stack([m.T for m in mats]).astype("f4").tobytes()}

    def _axes(self):
        axes = list(self.axes or [])
        return axes + [(np.zeros(3), np.zeros(3))] * (MAX_TSM_SLOTS - len(axes))

    def defines(self, light_count: int, pixel_samples: int = 1,
                single_scatter: bool = True) -> dict:
        d = {"TSM_ENABLED": 1, "TSM_SIZE": self.size,
             "TSM_INTERLEAVE": interleave(pixel_samples),
             "TSM_SINGLE_SCATTER": int(single_scatter)}
        for k in range(light_count):
            d[f"LIGHT{k}_TSM"] = self.slots.get(k, -1)
        return d


def _medium_key(trans) -> tuple:
    return (tuple(float(x) for x in trans.sigma_s_scene),
            tuple(float(x) for x in trans.sigma_a_scene))


def interleave(pixel_samples: int) -> int:
    """Texels of each walk block one sample visits out of four: 4 when every pixel's
    samples tile 2×2 blocks (pixelSamples even), else 1 (every sample walks all)."""
    return 4 if pixel_samples % 2 == 0 else 1


def gather_levels(size: int, texel: float, sigma_tr_min: float) -> int:
    """Mip levels whose blocks reach KERNEL_EXTENT diffusion lengths (≥ 1, ≤ log2(size)−1):
    level l's block reaches at least 2^l texels around the exit point."""
    top = max(int(np.log2(size)) - 1, 1)
    if not (sigma_tr_min > 0.0) or not np.isfinite(sigma_tr_min):
        return top
    reach = KERNEL_EXTENT / sigma_tr_min / max(texel, 1e-30)
    return int(np.clip(np.ceil(np.log2(max(reach, 1.0))) + 1, 1, top))


def texel_axes(clip: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """World vectors of one level-0 texel step along the capture's u and v."""
    inv = np.linalg.inv(clip)
    step = 2.0 / size
    return inv[:3, 0] * step, inv[:3, 1] * step


@dataclass(frozen=True)
class _SlotView:
    """How one capture slot sees its light's prims: an orthographic view along a
    directional light, a perspective one from a local light outside their bounding sphere."""
    clip: np.ndarray
    origin: tuple               # (to-light, 0) or (position, 1)
    to_light: np.ndarray        # at the prims' centre (the splat's far-side direction)
    texel: float                # world units per level-0 texel at the prims' centre
    axes: tuple                 # world steps of one texel along u and v there
    perspective: bool = False
    tan_half: float = 0.0
    distance: float = 0.0       # light → the prims' centre
    size: int = 0

    def flux_uniforms(self, light) -> dict:
        if self.perspective:
            return {"u_texel_tan": 2.0 * self.tan_half / self.size,
                    "u_tan_half": self.tan_half}
        return {"u_texel_flux": tuple(float(e) * self.texel * self.texel
                                      for e in light.irradiance)}


def _slot_view(light, centre, radius, size: int) -> _SlotView | None:
    """The slot's view of the prims' bounding sphere, or None when a local light lies
    inside it (no one view holds the prims: the light gets no capture, with a warning)."""
    if kind_of(light).directional:
        clip = distant_clip(light.to_light, centre, radius)
        to = np.asarray(light.to_light, float)
        return _SlotView(clip, (*to, 0.0), to, 2.0 * radius / size, texel_axes(clip, size))
    made = perspective_clip(light.position, centre, radius)
    if made is None:
        return None
    clip, tan_half = made
    to = np.asarray(light.position, float) - centre
    dist = float(np.linalg.norm(to))
    texel = 2.0 * tan_half * dist / size
    world_from_view = look_at(light.position, centre, _up_for(-to / dist))
    axes = (world_from_view[:3, 0] * texel, world_from_view[:3, 1] * texel)
    return _SlotView(clip, (*np.asarray(light.position, float), 1.0), to / dist, texel, axes,
                     True, tan_half, dist, size)


def _up_for(forward) -> np.ndarray:
    return np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([0.0, 1.0, 0.0])


class TsmCapturePass:
    def __init__(self, param):
        self.param = param
        self._front = RenderTarget(param.ctx, (4, 4, 4, 4))
        self._back = RenderTarget(param.ctx, (1,))
        self._mips = BoxMips(param.ctx, param.programs)
        self._batches = MergedMeshes(param, "capture")   # small prims drawn as one
        self._key = None
        self.state: TsmCapture | None = None
        self._version = 0
        self._notes: list = []          # the lights it could not serve (per frame, stats)

    def run(self, layout, prims, shadows, material_versions) -> TsmCapture | None:
        """The capture of ``prims`` ((GpuMesh, MaterialData): the frame's glow prims) from
        every light ``tsm_lights`` serves, redrawn only when what it depends on changed
        (the lights, their shadow tiles, the prims' versions and materials)."""
        lights = tsm_lights(layout)
        if not lights or not prims:
            self.state, self._key = None, None
            return None
        light_keys = layout.key()
        key = (self.param.settings.tsm_size, tuple(light_keys[i] for i in lights),
               tuple(shadows.tile_keys[layout.first_tile[i]] if layout.first_tile[i] >= 0
                     else None for i in lights) if shadows.tile_keys else (),
               tuple((g.prim_path, g.geometry_version, g.transform_version,
                      material_versions.get(m.prim_path)) for g, m in prims))
        if key == self._key:
            self.param.stats.approximations.extend(self._notes)
            if self.state is not None:
                self._bind()
            return self.state
        prims = [(g, m.translucent) for g, m in prims]
        shadow_atlas = shadows.texture
        st = self.param.settings
        size = st.tsm_size
        ctx = self.param.ctx
        self._front.ensure(size * len(lights), size)
        self._back.ensure(size * len(lights), size)
        self._mips.prepare(self._front.textures)   # before drawing into them (gl/mips.py)
        lo = np.min([g.data.world_bounds()[0] for g, _ in prims], axis=0)
        hi = np.max([g.data.world_bounds()[1] for g, _ in prims], axis=0)
        centre = (lo + hi) / 2.0
        radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9) * MARGIN
        texel = 2.0 * radius / size
        views = {i: _slot_view(layout.lights[i], centre, radius, size) for i in lights}
        self._notes = [(layout.lights[i].prim_path, ("lies inside the translucent prims' "
                        "bounds: no capture view holds them, so it adds no glow (its direct "
                        "light stays)")) for i in lights if views[i] is None]
        self.param.stats.approximations.extend(self._notes)
        lights = [i for i in lights if views[i] is not None]
        if not lights:
            self.state, self._key = None, key
            return None
        programs = {}
        for i in lights:
            variant = (layout.first_tile[i] >= 0, glsl_id(layout.lights[i]),
                       views[i].perspective)
            if variant not in programs:
                programs[variant] = self.param.programs.program(
                    "forward.vert", "tsm_capture.frag", {
                        **layout.light_defines(), "TSM_SHADOWED": int(variant[0]),
                        "TSM_LIGHT_TYPE": variant[1], "TSM_PERSPECTIVE": int(variant[2]),
                        "SHADOW_PCF_RADIUS": st.shadow_pcf})
        back = self.param.programs.program("forward.vert", "tsm_capture.frag",
                                           {"TSM_BACK_FACES": 1})
        for prog in programs.values():
            set_uniforms(prog, {**layout.uniforms(),
                                "u_shadow_bias_texels": st.shadow_bias_texels,
                                "u_shadow_pcf": st.shadow_pcf})
        clips = []
        # small single-sided prims of one medium draw as one mesh (render/batches.py)
        drawn = self._batches.draws(prims, group_of=lambda item: _medium_key(item[1]),
                                    include=lambda g: not g.data.double_sided)
        with self.param.timed_pass("tsm_capture"):
            shadow_atlas.use(Unit.SHADOW_ATLAS)
            self._front.begin((0.0, 0.0, 0.0, 0.0), 1.0)
            self._back.fbo.use()
            self._back.fbo.clear(NO_BACK_FACE, 0.0, 0.0, 0.0, depth=1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            ctx.disable(moderngl.BLEND)
            for slot, i in enumerate(lights):
                light, view = layout.lights[i], views[i]
                front = programs[(layout.first_tile[i] >= 0, glsl_id(light), view.perspective)]
                clips.append(view.clip)
                viewport = (slot * size, 0, size, size)
                shadow_texel = layout.texel_world[i] * (view.distance if view.perspective else 1.0)
                common = {"u_clip_from_world": mat4_bytes(view.clip), "u_light": i,
                          "u_origin": tuple(float(x) for x in view.origin)}
                set_uniforms(front, {**common, "u_capture_bias": CAPTURE_BIAS_TEXELS * shadow_texel,
                                     **view.flux_uniforms(light)})
                set_uniforms(back, common)
                # back faces first: the front draw reads their metric for the chord
                self._back.fbo.use()
                self._back.fbo.viewport = viewport
                for g, _ in drawn:
                    self._draw(back, g, "front")
                self._back.textures[0].use(Unit.TSM_BACK_INPUT)
                self._front.fbo.use()
                self._front.fbo.viewport = viewport
                for g, trans in drawn:
                    set_uniforms(front, medium_uniforms(trans))
                    self._draw(front, g, "back")
            ctx.disable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            self._mips.build(self._front.textures)   # (the back metric stays single-level)
            for tex in self._front.textures:
                tex.filter = (moderngl.NEAREST_MIPMAP_NEAREST, moderngl.NEAREST)
        sigma_tr = [np.sqrt(3.0 * t.sigma_a_scene * (t.sigma_s_scene + t.sigma_a_scene))
                    for _, t in prims]
        levels = gather_levels(size, max(views[i].texel for i in lights),
                               float(np.min(sigma_tr)))
        self._version += 1
        self.state = TsmCapture({i: slot for slot, i in enumerate(lights)}, clips, levels, size,
                                texel, [views[i].axes for i in lights],
                                [views[i].to_light for i in lights], centre, radius,
                                self._version, [views[i].origin for i in lights],
                                [views[i].texel for i in lights],
                                sum(1 for i in lights if layout.lights[i].light_type
                                    != LightType.DOME_SAMPLE))
        self._key = key
        self._bind()
        return self.state

    def _draw(self, prog, g, cull: str):
        ctx = self.param.ctx
        if g.data.double_sided:
            ctx.disable(moderngl.CULL_FACE)
            if cull == "front":
                return                      # an open surface has no back-face chord
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = cull
            ctx.front_face = "cw" if np.linalg.det(g.data.world_from_object[:3, :3]) < 0 else "ccw"
        g.draw(prog)

    def _bind(self):
        for tex, unit in zip(self._front.textures, (Unit.TSM_FLUX, Unit.TSM_POSITION,
                                                     Unit.TSM_REFLECTED, Unit.TSM_NORMAL)):
            tex.use(unit)
        self._back.textures[0].use(Unit.TSM_BACK_METRIC)

    def textures(self):
        """(flux, position, reflected, normal, back metric) textures (tests read them)."""
        return (*self._front.textures, *self._back.textures)

    def release(self):
        self._batches.release()
        self._mips.release()
        self._front.release()
        self._back.release()
        self.state, self._key = None, None
