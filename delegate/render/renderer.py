"""The Renderer orders passes; it owns no scene parsing and no shading.

    sync → shadow (cached) → accumulate + SH per translucent prim (cached) → forward → resolve

A Renderer kept alive across frames keeps its context, programs, GPU prims and caches;
``close()`` finalizes every GPU prim and releases GL objects (the context too when it
created it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..gl.context import create_context, make_current, park_framebuffer
from ..passes.accumulate import AccumulatePass
from ..passes.forward import ForwardPass, resolve
from ..passes.sh_project import ShProjectPass
from ..passes.shadow import ShadowPass
from ..passes.thickness_peel import THICKNESS_ATLAS_UNIT, ThicknessPeelPass
from ..settings import RenderSettings
from ..snapshot import CameraData, LightData, LightType, SceneSnapshot
from .camera_math import camera_from_world, clip_from_camera, image_size
from .frame import DEFAULT_AOVS, AOV_CHANNELS, Frame
from .light_layout import layout_lights
from .param import RenderParam
from .render_index import RenderIndex

# The camera light (usdrecord's default when a stage has no lights): a distant light
# along the view whose irradiance makes a white Lambert surface facing it read 1.0.
CAMERA_LIGHT_IRRADIANCE = float(np.pi)


@dataclass(frozen=True)
class View:
    camera: CameraData
    width: int
    height: int
    camera_from_world: np.ndarray
    clip_from_world: np.ndarray

    @classmethod
    def of(cls, camera: CameraData, width: int, height: int) -> "View":
        cfw = camera_from_world(camera)
        return cls(camera, width, height, cfw, clip_from_camera(camera, width / height) @ cfw)

    def sees(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Conservative frustum test of a world box (False only when fully outside)."""
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        clip = corners @ self.clip_from_world.T
        w = clip[:, 3]
        for axis in range(3):
            if np.all(clip[:, axis] > w) or np.all(clip[:, axis] < -w):
                return False
        return True


class Renderer:
    def __init__(self, settings: RenderSettings | None = None, ctx=None, profile: bool = False):
        """``profile``: measure per-pass GPU time into ``frame.stats["gpu_ms"]`` (adds a
        GPU sync after each pass)."""
        self.settings = (settings or RenderSettings()).validate()
        self._own_ctx = ctx is None
        self.ctx = make_current(ctx or create_context())
        self.param = RenderParam(self.ctx, self.settings, profile)
        self.index = RenderIndex()
        self.shadow = ShadowPass(self.param)
        self.accumulate = AccumulatePass(self.param)
        self.sh_project = ShProjectPass(self.ctx, self.param.programs)
        self.forward = ForwardPass(self.param)
        self.thickness_peel = ThicknessPeelPass(self.param)
        self._shadow_key = None
        self._sh_cache: dict[str, tuple[tuple, object]] = {}

    def render(self, snapshot: SceneSnapshot, camera: CameraData, dirty=None,
               aovs=DEFAULT_AOVS) -> Frame:
        t0 = time.perf_counter()
        make_current(self.ctx)  # another Renderer's context may be current (see make_current)
        self.param.new_frame()
        unknown = [a for a in aovs if a not in AOV_CHANNELS]
        if unknown:
            from ..errors import SettingsError
            raise SettingsError(f"unknown AOV {unknown[0]!r} (known: {', '.join(AOV_CHANNELS)})")
        self.index.sync(snapshot, dirty, self.param)
        width, height = image_size(camera, self.settings.width, self.settings.height)
        view = View.of(camera, width, height)
        drawn = [g for g in self.index.meshes.values() if g.data.visible]
        layout = layout_lights(self._lights(snapshot, camera), _bounds(drawn),
                               self.settings.shadow_map_size)
        shadow_atlas = self._shadows(layout, drawn)
        in_view = [g for g in drawn if view.sees(*g.data.world_bounds())]
        sh = self._translucency(snapshot, layout, in_view, shadow_atlas)
        draws = [(g, snapshot.material_of(g.data), sh.get(g.prim_path)) for g in in_view]
        if self.settings.peeled_thickness and self.thickness_peel.atlas is not None:
            self.thickness_peel.atlas.use(THICKNESS_ATLAS_UNIT)
        samples = self.forward.run(draws, view, layout, shadow_atlas, width, height, aovs)
        frame_aovs = resolve(samples, self.settings.pixel_samples, aovs)
        wall_ms = (time.perf_counter() - t0) * 1e3
        stats = {"time": snapshot.time_code, "wall_ms": round(wall_ms, 3), **self.param.stats.as_dict()}
        return Frame(width, height, frame_aovs, self._metadata(snapshot, view, wall_ms), stats)

    # --- passes ------------------------------------------------------------------
    def _shadows(self, layout, casters):
        if not layout.tiles or not casters:
            self._shadow_key = None
            return self.shadow.dummy_atlas()
        key = (layout.key(), layout.tile_size,
               tuple((g.prim_path, g.geometry_version, g.transform_version) for g in casters))
        if key != self._shadow_key:
            self.shadow.run(layout, casters)
            if self.settings.peeled_thickness:
                self.thickness_peel.run(layout, casters)
            self._shadow_key = key  # part of every SH cache key: stale entries are redone
        return self.shadow.atlas

    def _translucency(self, snapshot, layout, in_view, shadow_atlas) -> dict:
        st = self.settings
        lit = any(t >= 0 for t in layout.first_tile)
        if not (st.translucency and lit):
            return {}
        out = {}
        for g in in_view:
            material = snapshot.material_of(g.data)
            if material is None or material.translucent is None:
                continue
            key = (self._shadow_key, g.geometry_version, g.transform_version,
                   self.index.material_versions.get(material.prim_path),
                   st.cube_face_size, st.proxy_triangles, st.accumulation_point)
            cached = self._sh_cache.get(g.prim_path)
            if cached is None or cached[0] != key:
                self.accumulate.run(g, layout, shadow_atlas, material.translucent.ior)
                with self.param.timed_pass("sh_project"):
                    buf = self.sh_project.run(self.accumulate.atlas, st.cube_face_size,
                                              max(len(layout.lights), 1))
                if cached is not None and cached[1] is not buf:
                    cached[1].release()
                cached = self._sh_cache[g.prim_path] = (key, buf)
            out[g.prim_path] = cached[1]
        for path in [p for p in self._sh_cache if p not in self.index.meshes]:
            self._sh_cache.pop(path)[1].release()  # the prim left the stage
        return out

    # --- scene helpers -------------------------------------------------------------
    def _lights(self, snapshot: SceneSnapshot, camera: CameraData) -> list[LightData]:
        if snapshot.lights or not self.settings.camera_light:
            return list(snapshot.lights)
        e = (CAMERA_LIGHT_IRRADIANCE,) * 3
        return [LightData("/__hdjade_camera_light", LightType.CAMERA, camera.world_from_camera,
                          (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), irradiance=e, shadow=False)]

    def _metadata(self, snapshot: SceneSnapshot, view: View, wall_ms: float) -> dict:
        return {
            "worldToCamera": view.camera_from_world, "worldToNDC": view.clip_from_world,
            "timeCode": _finite_time(snapshot.time_code), "hdjade:stage": snapshot.stage_path,
            "hdjade:camera": view.camera.prim_path, "hdjade:settings": self.settings.as_dict(),
            "hdjade:version": __version__, "hdjade:renderTimeMs": round(wall_ms, 3),
            "hdjade:metersPerUnit": float(snapshot.meters_per_unit),
        }

    def close(self):
        make_current(self.ctx)
        park_framebuffer(self.ctx)
        for _, buf in self._sh_cache.values():
            buf.release()
        self._sh_cache.clear()
        self.index.finalize(self.param)
        for p in (self.shadow, self.thickness_peel, self.accumulate, self.sh_project,
                  self.forward):
            p.release()
        self.param.release()
        if self._own_ctx:
            self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _bounds(meshes):
    if not meshes:
        return np.zeros(3), np.ones(3)
    b = [g.data.world_bounds() for g in meshes]
    return np.min([x[0] for x in b], axis=0), np.max([x[1] for x in b], axis=0)


def _finite_time(t: float) -> float:
    """USD's default time is NaN and 'earliest' is -DBL_MAX: store both as NaN."""
    return float(t) if np.isfinite(t) and abs(t) < 1e300 else float("nan")
