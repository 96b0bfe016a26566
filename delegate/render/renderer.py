"""The Renderer orders passes; it owns no scene parsing and no shading.

    sync → shadow → accumulate + SH per translucent prim (both only for changed lights:
         render/light_cache.py)
         → per tile: forward → resolve (GPU) → readback (pixel-buffer object, asynchronous)

``render`` returns a Frame; ``submit`` returns a PendingFrame whose last readback is
still in flight, so a caller can queue frame N+1 before fetching and writing frame N;
``render_bands`` streams a frame too big to hold whole, one tile row at a time.
A Renderer kept alive across frames keeps its context, programs, GPU prims and caches;
``close()`` finalizes every GPU prim and releases GL objects (the context too when it
created it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import logging

import numpy as np

from .. import __version__
from ..gl.context import create_context, make_current, park_framebuffer
from ..passes.accumulate import AccumulatePass
from ..gl.readback import Readback
from ..passes.forward import ForwardPass
from ..passes.resolve import ResolvePass
from ..passes.sh_project import ShProjectPass
from ..passes.shadow import ShadowPass
from ..passes.thickness_peel import ThicknessPeelPass
from ..passes.tsm_capture import TsmCapturePass
from ..passes.tsm_vertex_glow import TsmVertexGlowPass
from ..settings import RenderSettings
from ..snapshot import CameraData, LightData, LightType, SceneSnapshot
from .camera_math import camera_from_world, clip_from_camera, image_size
from .frame import DEFAULT_AOVS, AOV_CHANNELS, Frame
from .frame_assembly import (Band, BandedFrame, FrameJob, PendingFrame, frame_arrays,
                             store_tile)
from ..translucency.cache import TranslucencyCache
from ..translucency.planner import TranslucencyPlanner
from ..translucency.tiers import TIERS
from .light_cache import LightPassCache
from .light_layout import layout_lights, shadowless_local_lights
from .param import RenderParam
from .render_index import RenderIndex
from .tiling import Tile, plan_tiles, tile_from_frame_ndc, tile_rows
from . import memory

log = logging.getLogger(__name__)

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

    def tile(self, tile: Tile) -> "View":
        """The camera sub-frustum of ``tile`` (its pixels keep their full-frame samples)."""
        clip = tile_from_frame_ndc(self.width, self.height, tile) @ self.clip_from_world
        return View(self.camera, tile.width, tile.height, self.camera_from_world, clip)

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
        self.resolve = ResolvePass(self.param)
        self.readback = Readback(self.ctx)
        self.thickness_peel = ThicknessPeelPass(self.param)
        self.tsm_capture = TsmCapturePass(self.param)
        self.tsm_vertex_glow = TsmVertexGlowPass(self.param)
        self.lights = LightPassCache(self)
        self.translucency = TranslucencyCache(self)
        self.planner = TranslucencyPlanner(self)
        self._warned: set[str] = set()          # lights already warned about

    def render(self, snapshot: SceneSnapshot, camera: CameraData, dirty=None,
               aovs=DEFAULT_AOVS, half: bool = False) -> Frame:
        """One frame as arrays; ``half``: colour-like AOVs as float16 (for a half output)."""
        return self.submit(snapshot, camera, dirty, aovs, half).result()

    def submit(self, snapshot: SceneSnapshot, camera: CameraData, dirty=None,
               aovs=DEFAULT_AOVS, half: bool = False, progress=None) -> PendingFrame:
        """Render a frame and queue its readback; fetch it with ``result()`` (after queueing
        the next frame, to overlap the two). ``progress(tiles_done, tiles_total)`` is
        called after each tile is drawn."""
        job, scene = self._prepare(snapshot, camera, dirty, aovs, half)
        job.arrays = frame_arrays(job.width, job.height, job.aovs, half)
        last = None
        for done, tile in enumerate(scene.tiles, 1):
            ticket = self._draw_tile(scene, job, tile)
            if progress is not None:
                progress(done, len(scene.tiles))
            if last is not None:
                store_tile(last, job.arrays)      # tile k's copy overlaps tile k+1's drawing
            last = ticket
        job.submit_ms = (time.perf_counter() - job.started) * 1e3
        return PendingFrame(job, last)

    def render_bands(self, snapshot: SceneSnapshot, camera: CameraData, dirty=None,
                     aovs=DEFAULT_AOVS, half: bool = False, progress=None) -> BandedFrame:
        """A frame streamed one tile row at a time (memory: one band, not the frame);
        ``progress`` as for :meth:`submit`."""
        job, scene = self._prepare(snapshot, camera, dirty, aovs, half, banded=True)
        job.submit_ms = (time.perf_counter() - job.started) * 1e3
        return BandedFrame(job, self._bands(scene, job, progress))

    def streams(self, camera: CameraData, aovs=DEFAULT_AOVS, half: bool = False) -> bool:
        """True when this camera's frame is too big to hold whole (use ``render_bands``)."""
        width, height = image_size(camera, self.settings.width, self.settings.height)
        return memory.frame_streams(width, height, aovs, half)

    def _bands(self, scene, job, progress=None):
        done = 0
        for row in tile_rows(scene.tiles):
            y0, y1 = row[0].y0, row[0].y1
            arrays = frame_arrays(job.width, y1 - y0, job.aovs, job.half)
            pending = None
            for tile in row:
                ticket = self._draw_tile(scene, job, tile)
                done += 1
                if progress is not None:
                    progress(done, len(scene.tiles))
                if pending is not None:
                    store_tile(pending, arrays, (0, y0))
                pending = ticket
            store_tile(pending, arrays, (0, y0))
            yield Band(y0, y1, arrays)

    def _prepare(self, snapshot, camera, dirty, aovs, half, banded=False):
        t0 = time.perf_counter()
        make_current(self.ctx)  # another Renderer's context may be current (see make_current)
        self.param.new_frame()
        aovs = tuple(aovs)
        unknown = [a for a in aovs if a not in AOV_CHANNELS]
        if unknown:
            from ..errors import SettingsError
            raise SettingsError(f"unknown AOV {unknown[0]!r} (known: {', '.join(AOV_CHANNELS)})")
        width, height = image_size(camera, self.settings.width, self.settings.height)
        self.forward.layout(aovs)
        tiles = self._plan(width, height, aovs, half, banded)
        self.index.sync(snapshot, dirty, self.param)
        view = View.of(camera, width, height)
        drawn = [g for g in self.index.meshes.values() if g.data.visible]
        layout = layout_lights(self._lights(snapshot, camera), _bounds(drawn),
                               self.settings.shadow_map_size)
        shadow_atlas = self.lights.shadows(layout, drawn)
        in_view = [g for g in drawn if view.sees(*g.data.world_bounds())]
        sh, plans = self._translucency(snapshot, layout, in_view, shadow_atlas, view)
        draws = [(g, snapshot.material_of(g.data), sh.get(g.prim_path)) for g in in_view]
        self._warn_untranslucent(layout, draws)
        job = FrameJob(width, height, aovs, half, self._metadata(snapshot, view, 0.0),
                       self.param.stats, snapshot.time_code, t0, tiles=len(tiles))
        return job, _Scene(view, layout, shadow_atlas, draws, tiles)

    def _translucency(self, snapshot, layout, in_view, shadow_atlas, view):
        """Ask the plan what each translucent prim in view needs, run what its tier asks
        (delegate/translucency): the capture and the SH accumulation for the glow tiers,
        the vertex gather for the vertex tier. Returns (prim → SH buffer, the plans);
        opaque-tier prims get no buffer (no light crosses them), transmission-tier prims
        the empty one (their term reads no SH)."""
        st = self.settings
        prims = [(g, m) for g in in_view for m in [snapshot.material_of(g.data)]
                 if m is not None and m.translucent is not None]
        plans = self.planner.plan(snapshot, layout, prims, view) if st.translucency else {}
        tier = {path: TIERS[plan.tier] for path, plan in plans.items()}
        glow = [(g, m) for g, m in prims if tier.get(g.prim_path, TIERS["opaque"]).glow]
        sh = self.translucency.sh_buffers(layout, glow, shadow_atlas, self.lights.tile_keys,
                                          plans) if st.translucency else {}
        self.forward.tsm = self.translucency.capture(layout, glow, shadow_atlas,
                                                     self.lights.tile_keys,
                                                     self.index.material_versions)
        self.forward.tsm_glow = self.tsm_vertex_glow.run(
            [(g, m) for g, m in glow if tier[g.prim_path].vertex], self.forward.tsm,
            self.tsm_capture.version, self.index.material_versions,
            {p for p, plan in plans.items() if plan.bounce})
        self.forward.self_view = {p: plan.self_view for p, plan in plans.items()}
        self.forward.transmission = {p for p, t in tier.items() if t.term == "transmission"}
        if self.forward.transmission and any(t >= 0 for t in layout.first_tile):
            empty = self.forward.empty_sh_buffer()
            sh.update({p: empty for p in self.forward.transmission})
        self.param.stats.plans = plans
        return sh, plans

    def _plan(self, width, height, aovs, half, banded) -> list[Tile]:
        s = self.settings.pixel_samples
        side_w, side_h = memory.tile_shape(width, height, s, self.forward.bytes_per_sample(),
                                           aovs, half, self.settings.tile_size,
                                           memory.max_target_side(self.ctx), banded)
        return plan_tiles(width, height, side_w, side_h)

    def _draw_tile(self, scene, job, tile: Tile):
        view = scene.view if len(scene.tiles) == 1 else scene.view.tile(tile)
        draws = [d for d in scene.draws if len(scene.tiles) == 1 or
                 view.sees(*d[0].data.world_bounds())]
        self.forward.run(draws, view, scene.layout, scene.shadow_atlas, tile.width,
                         tile.height)
        dome = scene.layout.dome if self.settings.dome_background else None
        target, planes = self.resolve.run(self.forward.target, self.forward.attachments,
                                          job.aovs, tile.width, tile.height, job.half,
                                          dome, view.clip_from_world)
        with self.param.timed_pass("readback"):
            return self.readback.issue(target.fbo, planes, (tile.width, tile.height), tile)

    # --- scene helpers -------------------------------------------------------------
    def _warn_untranslucent(self, layout, draws):
        """Once per light: a shadowless local light on a translucent prim adds no glow."""
        if not self.settings.translucency or not any(
                m is not None and m.translucent is not None for _, m, _ in draws):
            return
        for path in shadowless_local_lights(layout):
            if path not in self._warned:
                self._warned.add(path)
                log.warning("%s: shadow:enable is false, so this light adds no translucency "
                            "(local lights read the glow's thickness from their shadow map); "
                            "enable its shadow for the glow", path)

    def _lights(self, snapshot: SceneSnapshot, camera: CameraData) -> list[LightData]:
        if snapshot.lights or not self.settings.camera_light:
            return list(snapshot.lights)
        e = (CAMERA_LIGHT_IRRADIANCE,) * 3
        return [LightData("/__hdjade_camera_light", LightType.CAMERA, camera.world_from_camera,
                          (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), irradiance=e, shadow=False)]

    def _metadata(self, snapshot: SceneSnapshot, view: View, wall_ms: float) -> dict:
        """EXR provenance; ``hdjade:renderTimeMs`` is set when the frame is fetched."""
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
        self.lights.release()
        self.translucency.release()
        self.planner.release()
        self.tsm_vertex_glow.release()          # before the meshes whose VAOs name its buffers
        self.index.finalize(self.param)
        for p in (self.shadow, self.thickness_peel, self.tsm_capture, self.accumulate, self.sh_project,
                  self.forward, self.resolve, self.readback):
            p.release()
        self.param.release()
        if self._own_ctx:
            self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@dataclass(frozen=True)
class _Scene:
    """What every tile of a frame draws."""
    view: View
    layout: object
    shadow_atlas: object
    draws: list
    tiles: list


def _bounds(meshes):
    if not meshes:
        return np.zeros(3), np.ones(3)
    b = [g.data.world_bounds() for g in meshes]
    return np.min([x[0] for x in b], axis=0), np.max([x[1] for x in b], axis=0)


def _finite_time(t: float) -> float:
    """USD's default time is NaN and 'earliest' is -DBL_MAX: store both as NaN."""
    return float(t) if np.isfinite(t) and abs(t) < 1e300 else float("nan")
