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

from ..gl.mips import BoxMips
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..prims.batches import MergedMeshes
from ..lighting.layout import distant_clip
from ..translucency.slots import MAX_TSM_SLOTS, tsm_lights
from ..snapshot import LightType
from ..gl.bindings import NO_BACK_FACE, Unit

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

    def uniforms(self) -> dict:
        mats = self.clip_from_world + [np.eye(4)] * (MAX_TSM_SLOTS - len(self.clip_from_world))
        return {"u_tsm_levels": self.levels,
                "u_tsm_texel": [float(self.texel)] * MAX_TSM_SLOTS,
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
        if key == self._key and self.state is not None:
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
        programs = {shadowed: self.param.programs.program("forward.vert", "tsm_capture.frag", {
            **layout.light_defines(), "TSM_SHADOWED": int(shadowed),
            "SHADOW_PCF_RADIUS": st.shadow_pcf})
            for shadowed in {layout.first_tile[i] >= 0 for i in lights}}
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
                light = layout.lights[i]
                front = programs[layout.first_tile[i] >= 0]
                clip = distant_clip(light.to_light, centre, radius)
                clips.append(clip)
                viewport = (slot * size, 0, size, size)
                shadow_texel = layout.texel_world[i]
                common = {"u_clip_from_world": mat4_bytes(clip), "u_light": i,
                          "u_to_light": tuple(float(x) for x in light.to_light)}
                set_uniforms(front, {**common, "u_capture_bias": CAPTURE_BIAS_TEXELS * shadow_texel,
                                     "u_texel_flux": tuple(float(e) * texel * texel
                                                           for e in light.irradiance)})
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
                    set_uniforms(front, {"u_sigma_s": tuple(float(x) for x in trans.sigma_s_scene),
                                         "u_sigma_a": tuple(float(x) for x in trans.sigma_a_scene)})
                    self._draw(front, g, "back")
            ctx.disable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            self._mips.build(self._front.textures)   # (the back metric stays single-level)
            for tex in self._front.textures:
                tex.filter = (moderngl.NEAREST_MIPMAP_NEAREST, moderngl.NEAREST)
        sigma_tr = [np.sqrt(3.0 * t.sigma_a_scene * (t.sigma_s_scene + t.sigma_a_scene))
                    for _, t in prims]
        levels = gather_levels(size, texel, float(np.min(sigma_tr)))
        self._version += 1
        self.state = TsmCapture({i: slot for slot, i in enumerate(lights)}, clips, levels, size,
                                texel, [texel_axes(c, size) for c in clips],
                                [np.asarray(layout.lights[i].to_light, float) for i in lights],
                                centre, radius, self._version)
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
