"""The Renderer orders passes; it owns no scene parsing and no shading. A frame is a
pipeline of values, each pass taking what it reads and returning what it made, and caching
its own output (the order: docs/design.md, "One frame, as values").

``render`` returns a Frame; ``submit`` a PendingFrame still reading back, so a caller can
queue frame N+1 before writing frame N; ``render_bands`` streams a frame too big to hold,
one tile row at a time. A Renderer kept alive keeps its context, programs, GPU prims and
caches; ``close()`` finalizes every GPU prim and releases GL objects (the context too when
it created it).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..frame import AOV_CHANNELS, DEFAULT_AOVS, Frame
from ..geometry.camera_math import camera_from_world, clip_from_camera, image_size
from ..gl.context import create_context, make_current, park_framebuffer
from ..gl.param import RenderParam
from ..gl.readback import Readback
from ..lighting.layout import layout_lights, shadowless_local_lights
from ..passes.forward import ForwardInputs, ForwardPass
from ..passes.resolve import ResolvePass
from ..passes.rsm import RsmPass
from ..passes.sh_bands import ShBandsPass, ShBuffers
from ..passes.shadow import ShadowPass
from ..passes.tsm_capture import TsmCapturePass
from ..passes.tsm_vertex_glow import TsmVertexGlowPass
from ..settings import RenderSettings
from ..snapshot import CameraData, LightData, LightType, Projection, SceneSnapshot
from ..translucency.planner import TranslucencyPlanner
from ..translucency.tiers import CHEAPEST, TIERS
from ..translucency.vertex_rule import VertexRule
from . import memory
from .frame_assembly import (
    Band,
    BandedFrame,
    FrameJob,
    PendingFrame,
    frame_arrays,
    store_tile,
)
from .render_index import RenderIndex
from .tiling import Tile, plan_tiles, tile_from_frame_ndc, tile_rows

log = logging.getLogger(__name__)

# The camera light (usdrecord's default when a stage has no lights): a distant light
# along the view whose irradiance makes a white Lambert surface facing it read 1.0.
CAMERA_LIGHT_IRRADIANCE = float(np.pi)
FOCUS_VIEWS = 4.0            # a prim wider than this many views is scenery, not the focus


@dataclass(frozen=True)
class View:
    camera: CameraData
    width: int
    height: int
    camera_from_world: np.ndarray
    clip_from_world: np.ndarray

    @classmethod
    def of(cls, camera: CameraData, width: int, height: int) -> View:
        cfw = camera_from_world(camera)
        return cls(camera, width, height, cfw, clip_from_camera(camera, width / height) @ cfw)

    def tile(self, tile: Tile) -> View:
        """The camera sub-frustum of ``tile`` (its pixels keep their full-frame samples)."""
        clip = tile_from_frame_ndc(self.width, self.height, tile) @ self.clip_from_world
        return View(self.camera, tile.width, tile.height, self.camera_from_world, clip)

    def focus(self, meshes):
        """(centre, radius) of what the camera sees closely: the bounding sphere of the
        prims at most FOCUS_VIEWS times as wide as the view at their distance (a figure
        filling the frame is; a floor or a wall is not), or None when none is."""
        cam = self.camera
        eye = cam.world_from_camera[:3, 3]
        half = cam.horizontal_aperture / 2.0
        boxes = []
        for g in meshes:
            lo, hi = g.data.world_bounds()
            radius = float(np.linalg.norm(hi - lo)) / 2.0
            depth = float(np.linalg.norm((lo + hi) / 2.0 - eye))
            width = half if cam.projection == Projection.ORTHOGRAPHIC else \
                half / cam.focal_length * depth
            if radius <= FOCUS_VIEWS * width:
                boxes.append((lo, hi))
        if not boxes:
            return None
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        return (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9)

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
        rule = VertexRule()
        self.planner = TranslucencyPlanner(self.settings, rule)
        self.shadow = ShadowPass(self.param)
        self.rsm = RsmPass(self.param)
        self.tsm_capture = TsmCapturePass(self.param)
        self.sh_bands = ShBandsPass(self.param)
        self.tsm_vertex_glow = TsmVertexGlowPass(self.param, rule)
        self.forward = ForwardPass(self.param)
        self.resolve = ResolvePass(self.param)
        self.readback = Readback(self.ctx)
        self._last_notes: tuple = ()           # the last frame's approximations (warned)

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
        in_view = [g for g in drawn if view.sees(*g.data.world_bounds())]
        focus = view.focus(in_view)
        layout = layout_lights(self._lights(snapshot, camera), _bounds(drawn),
                               self.settings.shadow_map_size, self._dome_samples(), focus)
        shadows = self.shadow.run(layout, drawn)
        opaque = [(g, m) for g in drawn for m in [snapshot.material_of(g.data)]
                  if m is None or m.translucent is None]
        rsm = self.rsm.run(layout, opaque, shadows, focus, self.index.material_versions,
                           in_view)
        inputs = dataclasses.replace(
            self._translucency(snapshot, layout, in_view, shadows, view, rsm), rsm=rsm)
        draws = [(g, snapshot.material_of(g.data), inputs.sh.get(g.prim_path)) for g in in_view]
        self._note_untranslucent(layout, draws, inputs)
        self._warn_approximations()
        job = FrameJob(width, height, aovs, half, self._metadata(snapshot, view, 0.0),
                       self.param.stats, snapshot.time_code, t0, tiles=len(tiles))
        return job, _Scene(view, inputs, draws, tiles)

    def _translucency(self, snapshot, layout, in_view, shadows, view, rsm) -> ForwardInputs:
        """What the forward pass reads of the translucency: each translucent prim's plan
        (delegate/translucency), then what its tier asks — the capture and the SH bands for
        the glow tiers, the vertex gather for the vertex tier. Prims of a tier without glow
        get no SH buffer (no light crosses them) unless their tier shades with a term of
        its own (the zero buffer: their term reads no SH)."""
        st = self.settings
        versions = self.index.material_versions
        prims = [(g, m) for g in in_view for m in [snapshot.material_of(g.data)]
                 if m is not None and m.translucent is not None]
        plans = self.planner.plan(layout, prims, view, versions, self.index.meshes) \
            if st.translucency else {}
        tier = {path: TIERS[plan.tier] for path, plan in plans.items()}
        glow = [(g, m) for g, m in prims if tier.get(g.prim_path, CHEAPEST).glow]
        capture = self.tsm_capture.run(layout, glow, shadows, versions) \
            if st.translucency and st.translucency_model == "tsm" else None
        sh = self.sh_bands.run(layout, glow, shadows, plans, versions, self.index.meshes) \
            if st.translucency else ShBuffers({})
        vertex = [(g, m) for g, m in glow if tier[g.prim_path].vertex]
        gathered = self.tsm_vertex_glow.run(vertex, capture, layout, shadows, versions,
                                            {p for p, plan in plans.items() if plan.bounce},
                                            rsm)
        own_term = {p for p, t in tier.items() if t.term is not None}
        if own_term and any(t >= 0 for t in layout.first_tile):
            sh = ShBuffers({**sh.buffers, **{p: self.sh_bands.zero() for p in own_term}})
        self.param.stats.plans = plans
        return ForwardInputs(layout, shadows, capture, gathered, sh, plans)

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
        self.forward.run(draws, view, scene.inputs, tile.width, tile.height)
        dome = scene.inputs.layout.dome if self.settings.dome_background else None
        target, planes = self.resolve.run(self.forward.target, self.forward.attachments,
                                          job.aovs, tile.width, tile.height, job.half,
                                          dome, view.clip_from_world)
        with self.param.timed_pass("readback"):
            return self.readback.issue(target.fbo, planes, (tile.width, tile.height), tile)

    # --- scene helpers -------------------------------------------------------------
    def _note_untranslucent(self, layout, draws, inputs):
        """Under the seed's model, a local light without a shadow map adds no glow (the
        capture notes its own: passes/tsm_capture.py)."""
        if not self.settings.translucency or not any(
                m is not None and m.translucent is not None for _, m, _ in draws):
            return
        if self.settings.translucency_model != "tsm":
            for path in shadowless_local_lights(layout):
                self.param.stats.approximations.append(
                    (path, ("shadow:enable is false: the seed's term reads a local light's "
                            "thickness from its shadow map, so it adds no translucency")))

    def _warn_approximations(self):
        """One warning per frame whose approximations differ from the last frame's."""
        notes = tuple(self.param.stats.approximations)
        if notes and notes != self._last_notes:
            log.warning("approximations this frame: %s",
                        "; ".join(f"{subject}: {what}" for subject, what in notes))
        self._last_notes = notes

    def _dome_samples(self) -> int:
        """A dome's shadowed samples under the default model (the seed's keeps its SH)."""
        st = self.settings
        return st.dome_samples if st.translucency_model == "tsm" else 0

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
        self.planner.release()
        self.tsm_vertex_glow.release()          # before the meshes whose VAOs name its buffers
        self.index.finalize(self.param)
        for p in (self.shadow, self.rsm, self.tsm_capture, self.sh_bands, self.forward,
                  self.resolve, self.readback):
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
    inputs: ForwardInputs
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
