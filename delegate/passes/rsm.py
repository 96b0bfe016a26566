"""Reflective shadow maps: one bounce of every stage light off the opaque surfaces it
lights (Dachsbacher & Stamminger 2005), onto every surface (``glsl/include/rsm.glsl``).

Per light a tile of ``rsmSize``² texels (tiles side by side in one atlas, box mipmapped)
seen from the light over the bounce region — the focus (what the camera sees closely)
widened RSM_REACH times, where the light that reaches it is reflected — or every prim
when there is no focus: orthographic along a directional light, perspective from a local
one. Opaque prims only: the light translucent prims reflect is the capture's bounce
(passes/tsm_capture.py). Redrawn only when the lights, their shadows or the prims change.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from ..gl.bindings import Unit
from ..gl.mips import BoxMips, level_count
from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..lighting.kinds import glsl_id, kind_of
from ..lighting.layout import MAX_LIGHTS, distant_clip, perspective_clip
from ..shading.materials import material_uniforms
from ..snapshot import LightType

RSM_REACH = 8.0           # the bounce region: the focus's sphere this many times wider
RSM_LOCAL_REACH = 0.7     # a local light's map: the region within this share of its distance
RSM_SKIP_LEVELS = 1       # the finest levels the gather skips (its own patch: cos ≈ 0)


@dataclass(frozen=True)
class RsmCapture:
    """The maps the gather reads: light index → tile, each tile's clip_from_world and
    texel size, the levels walked."""
    slots: dict
    clip_from_world: list
    texels: list
    size: int
    levels: int
    axes: list = None           # per tile: world steps of one level-0 texel along u, v
    receivers: frozenset = frozenset()   # the prims another map's surface can light
    version: int = 0            # counts the maps drawn (what depends on them keys on it)

    def uniforms(self) -> dict:
        pad = MAX_LIGHTS - len(self.clip_from_world)
        mats = self.clip_from_world + [np.eye(4)] * pad
        return {"u_rsm_clip_from_world": np.stack([m.T for m in mats]).astype("f4").tobytes(),
                "u_rsm_texel": [float(t) for t in self.texels] + [0.0] * pad,
                "u_rsm_levels": self.levels, "u_rsm_size": self.size}

    def defines(self, light_count: int) -> dict:
        d = {"RSM_ENABLED": 1}
        for k in range(light_count):
            d[f"LIGHT{k}_RSM"] = self.slots.get(k, -1)
        return d


def bounce_lights(layout) -> list[int]:
    """The layout's lights whose bounce is mapped: the stage's (not a dome's samples)."""
    return [i for i, light in enumerate(layout.lights)
            if light.light_type != LightType.DOME_SAMPLE and not kind_of(light).ambient]


class RsmPass:
    """Owns the map atlas; the Renderer calls ``run`` per frame and ``release`` at close."""

    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (4, 4, 4))
        self._mips = BoxMips(param.ctx, param.programs)
        self._key = None
        self.state: RsmCapture | None = None
        self._version = 0
        self._planar: dict = {}          # prim → (geometry version, planar)

    def run(self, layout, prims, shadows, focus, material_versions,
            receivers=()) -> RsmCapture | None:
        """``prims``: (GpuMesh, MaterialData|None) of the opaque prims drawn (the maps'
        emitters); ``receivers``: the prims drawn (GpuMesh); ``focus`` (centre, radius) or
        None."""
        st = self.param.settings
        lights = bounce_lights(layout)
        if not st.bounce or not lights or not prims:
            self.state = self._key = None
            return None
        centre, radius = _region(prims, focus)
        light_keys = layout.key()
        key = (st.rsm_size, tuple(light_keys[i] for i in lights), tuple(shadows.tile_keys),
               tuple(np.round(centre, 6)), round(radius, 6),
               tuple((g.prim_path, g.geometry_version, g.transform_version,
                      material_versions.get(m.prim_path) if m is not None else None)
                     for g, m in prims), tuple(g.prim_path for g in receivers))
        if key == self._key and self.state is not None:
            self._bind()
            return self.state
        views = {i: _view(layout.lights[i], centre, radius, st.rsm_size) for i in lights}
        lights = [i for i in lights if views[i] is not None]
        if not lights:
            self.state = self._key = None
            return None
        size = st.rsm_size
        self._target.ensure(size * len(lights), size)
        self._mips.prepare(self._target.textures)
        with self.param.timed_pass("rsm"):
            shadows.bind()
            self._target.begin((0.0, 0.0, 0.0, 0.0), 1.0)
            ctx = self.param.ctx
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
            for slot, i in enumerate(lights):
                self._target.fbo.viewport = (slot * size, 0, size, size)
                self._draw_light(layout, i, views[i], prims)
            self._mips.build(self._target.textures)
            for tex in self._target.textures:
                tex.filter = (moderngl.NEAREST_MIPMAP_NEAREST, moderngl.NEAREST)
        levels = level_count((size, size)) - RSM_SKIP_LEVELS
        self._version += 1
        self.state = RsmCapture({i: slot for slot, i in enumerate(lights)},
                                [views[i][0] for i in lights], [views[i][2] for i in lights],
                                size, levels, [_axes(views[i], centre, size) for i in lights],
                                self._receivers(receivers, prims), self._version)
        self._key = key
        self._bind()
        return self.state

    def _draw_light(self, layout, i, view, prims):
        clip, perspective, texel, tan_half, origin = view
        prog = self.param.programs.program("forward.vert", "rsm_capture.frag", {
            **layout.light_defines(), "RSM_LIGHT_TYPE": glsl_id(layout.lights[i]),
            "RSM_PERSPECTIVE": int(perspective),
            "RSM_SHADOWED": int(layout.first_tile[i] >= 0),
            "SHADOW_PCF_RADIUS": self.param.settings.shadow_pcf})
        st = self.param.settings
        set_uniforms(prog, {**layout.uniforms(), "u_clip_from_world": mat4_bytes(clip),
                            "u_light": i, "u_origin": origin,
                            "u_texel": float(2.0 * tan_half / st.rsm_size) if perspective
                            else float(texel), "u_tan_half": float(tan_half),
                            "u_shadow_bias_texels": st.shadow_bias_texels,
                            "u_shadow_pcf": st.shadow_pcf})
        for g, material in prims:
            u = material_uniforms(material)
            set_uniforms(prog, {"u_use_vertex_color": u["u_use_vertex_color"],
                                "u_albedo": u["u_diffuse"] if material is not None
                                else (0.5, 0.5, 0.5), "u_double_sided": g.data.double_sided})
            g.draw(prog)

    def _receivers(self, receivers, prims) -> frozenset:
        """The prims a map's surface can light: every one but a lone planar emitter (a
        plane cannot light itself)."""
        emitters = {g.prim_path for g, _ in prims}
        out = set()
        for g in receivers:
            others = emitters - {g.prim_path}
            if others or (g.prim_path in emitters and not self._is_planar(g)):
                out.add(g.prim_path)
        return frozenset(out)

    def _is_planar(self, g) -> bool:
        hit = self._planar.get(g.prim_path)
        if hit is None or hit[0] != g.geometry_version:
            n = np.asarray(g.data.normals, float)
            planar = len(n) == 0 or bool(np.all(np.abs(n - n[0]).max(axis=1) < 1e-4))
            hit = self._planar[g.prim_path] = (g.geometry_version, planar)
        return hit[1]

    def textures(self):
        """(position, normal, power) of the map atlas (tests read them)."""
        return tuple(self._target.textures)

    def _bind(self):
        for tex, unit in zip(self._target.textures,
                             (Unit.RSM_POSITION, Unit.RSM_NORMAL, Unit.RSM_POWER)):
            tex.use(unit)

    def release(self):
        self._mips.release()
        self._target.release()
        self.state = self._key = None


def _axes(view, centre, size: int) -> tuple[np.ndarray, np.ndarray]:
    """World steps of one level-0 texel along the map's u and v at the region's centre."""
    clip = view[0]
    inv = np.linalg.inv(clip)
    c = clip @ np.r_[centre, 1.0]
    ndc = c[:3] / c[3]

    def at(du, dv):
        p = inv @ np.r_[ndc[0] + du, ndc[1] + dv, ndc[2], 1.0]
        return p[:3] / p[3]
    step = 2.0 / size
    return at(step, 0.0) - at(0.0, 0.0), at(0.0, step) - at(0.0, 0.0)


def _region(prims, focus) -> tuple[np.ndarray, float]:
    """The bounce region: the focus widened RSM_REACH times, else every prim's bounds."""
    if focus is not None:
        return np.asarray(focus[0], float), float(focus[1]) * RSM_REACH
    lo = np.min([g.data.world_bounds()[0] for g, _ in prims], axis=0)
    hi = np.max([g.data.world_bounds()[1] for g, _ in prims], axis=0)
    return (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9)


def _view(light, centre, radius, size: int):
    """(clip, perspective, texel at the centre, tan of the half field, origin) of a light's
    map of the region, or None (a local light at the region's centre)."""
    if kind_of(light).directional:
        to = np.asarray(light.to_light, float)
        return distant_clip(to, centre, radius), False, 2.0 * radius / size, 0.0, (*to, 0.0)
    dist = float(np.linalg.norm(np.asarray(light.position, float) - centre))
    # a local light near the figure lies inside the wide bounce region: its map then holds
    # the part of the region within RSM_LOCAL_REACH of its distance (a ~90° view)
    made = perspective_clip(light.position, centre, min(radius, RSM_LOCAL_REACH * dist))
    if made is None:
        return None
    clip, tan_half = made
    return clip, True, 2.0 * tan_half * dist / size, tan_half, \
        (*np.asarray(light.position, float), 1.0)
