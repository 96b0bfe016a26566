"""Frame recording: what ``hdjade record`` and the service worker both call.

A ``Recorder`` holds one warm pipeline (stage, scene delegate, Renderer, GL context)
for one ``RecordOptions`` and writes each requested time code to an EXR atomically.
Create it inside the process that renders (never before a fork).

Frames overlap: told the next time code (``render_frame(t, next_time)``, or ``record``
over a list), the Recorder queues the next frame's rendering while this frame's EXR is
written by its writer thread (EXR compression runs outside the GIL), and returns once
this frame's file is complete. Frames too big to hold whole stream band by band.
"""

from __future__ import annotations

import logging
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from .errors import CameraError, EmptyRenderError, HdJadeError, SettingsError
from .frame import AOV_CHANNELS
from .frames import frame_list, output_path, parse_frames  # noqa: F401  (the record API)
from .limits import MAX_FRAMES
from .settings import RenderSettings, env_overrides

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class RecordOptions:
    usd_path: str
    output_pattern: str
    camera: str | None = None
    frames: str | None = None
    default_time: bool = False
    width: int | None = None         # None: not given (the settings' default, 960)
    height: int | None = None
    purposes: tuple[str, ...] = ("default", "proxy")
    complexity: str = "low"
    render_settings_prim: str | None = None
    mask: tuple[str, ...] = ()
    session_layer: str | None = None
    disable_camera_light: bool = False
    aovs: tuple[str, ...] = ("color",)
    settings: tuple[tuple[str, str], ...] = ()
    # The environment layer (HDJADE_SET pairs); None: read this process's environment
    # (hdjade record). The service stores the submitter's, so a worker's cannot matter.
    environment: tuple[tuple[str, str], ...] | None = None


def frame_is_done(path: str, width: int, height: int, aovs) -> bool:
    from .io.exr import expected_channels, exr_is_complete
    from .io.images import image_format, image_is_complete
    if image_format(path).eight_bit:
        return image_is_complete(path, width, height)
    return exr_is_complete(path, width, height, expected_channels(aovs))


def resolve_settings(options: RecordOptions, stage=None) -> RenderSettings:
    """Once per job, lowest first: defaults → environment (``HDJADE_SET``, or the pairs
    stored in ``options.environment``) → the file (render settings prim) → flags (``-w``,
    ``--imageHeight``, ``--purposes``, ``--complexity``, ``--disableCameraLight``, then
    ``--set``). Flags left at their defaults are not flags: they do not hide the layers
    below them."""
    environment = dict(options.environment) if options.environment is not None \
        else env_overrides()
    changes = RenderSettings.coerce(environment)
    if stage is not None and options.render_settings_prim:
        from .usd.render_settings import read_render_settings
        changes.update(RenderSettings.coerce(read_render_settings(stage,
                                                                  options.render_settings_prim)))
    changes.update(_record_flags(options))
    changes.update(RenderSettings.coerce(dict(options.settings)))
    return RenderSettings().replace(**changes)


def _record_flags(options: RecordOptions) -> dict:
    """The record options that were given (RecordOptions' defaults are usdrecord's)."""
    defaults = RecordOptions(options.usd_path, options.output_pattern)
    flags = {name: getattr(options, name) for name in ("width", "height")
             if getattr(options, name) is not None}
    if options.width is not None and options.height is None:
        flags["height"] = None  # -w alone: the height follows the camera's aspect
    if tuple(options.purposes) != defaults.purposes:
        flags["purposes"] = tuple(options.purposes)
    if options.complexity != defaults.complexity:
        flags["complexity"] = options.complexity
    if options.disable_camera_light:
        flags["camera_light"] = False
    return flags


class Recorder:
    """Warm renderer for one RecordOptions: a StageRenderer plus the output rules.
    Call ``close()`` (or use ``with``)."""

    def __init__(self, options: RecordOptions, profile: bool = False, inputs=None,
                 progress=None):
        """``profile``: per-pass GPU times in each frame's stats (``--stats`` turns it on).
        ``inputs``: an InputPolicy (delegate/usd/inputs.py) with the roots every file the
        render opens must lie in — layers (each checked before USD opens it), assets,
        MaterialX documents and their files; without roots only special files (FIFOs,
        devices, sockets) are refused. ``progress(tiles_done, tiles_total)``: called as
        each tile of a frame is drawn (a big frame draws in many)."""
        from .api import StageRenderer
        from .io.images import check_output
        from .usd.inputs import ANYWHERE
        from .usd.stage import open_stage
        unknown = [a for a in options.aovs if a not in AOV_CHANNELS]
        if unknown:
            raise SettingsError(f"--aovs: unknown AOV {unknown[0]!r} "
                                f"(known: {', '.join(AOV_CHANNELS)})")
        check_output(options.output_pattern, options.aovs, folder=False)   # before any frame
        self.options, self.inputs, self.progress = options, inputs or ANYWHERE, progress
        held = self.inputs.open_layers(options.usd_path, options.session_layer)
        stage = open_stage(options.usd_path, options.session_layer, list(options.mask) or None)
        del held  # the stage holds its layers now
        if self.inputs.roots:
            self.inputs.check_stage(stage)
        settings = resolve_settings(options, stage)
        self.pipeline = StageRenderer(stage, options.camera or _settings_camera(options, stage),
                                      settings, profile=profile, stage_path=options.usd_path,
                                      inputs=self.inputs)
        self.stage, self.settings = stage, self.pipeline.settings
        self._prefetch = None      # (time code, PendingFrame) rendered ahead
        self._pool: ThreadPoolExecutor | None = None

    def times(self) -> list[float]:
        return parse_frames(self.options.frames, self.options.default_time)

    def image_size(self) -> tuple[int, int]:
        from .geometry.camera_math import image_size
        camera = self.pipeline.camera_at(self.times()[0])
        return image_size(camera, self.settings.width, self.settings.height)

    @property
    def half(self) -> bool:
        """Colour-like AOVs are rendered and read back as half when the EXR stores half."""
        return self.settings.exr_type == "half"

    def render(self, time_code: float):
        """Render one time code to a Frame (no file written)."""
        return self.pipeline.render(time_code, self.options.aovs, self.half, self.progress)

    def render_frame(self, time_code: float, next_time: float | None = None) -> dict:
        """Render and write one frame atomically; returns its stats (with ``path``) once
        the file is complete. With ``next_time``, that frame is rendered while this one
        is written (the next call for ``next_time`` only fetches and writes it). An empty
        image (nothing drawn) is a warning, an EmptyRenderError in strict mode."""
        t0 = time.perf_counter()
        path = output_path(self.options.output_pattern, time_code, self.options.frames is not None)
        pending = self._take_prefetched(time_code)
        if pending is None and self._streams(time_code):
            stats = self._write_banded(path, time_code)
        else:
            frame = (pending or self._submit(time_code)).result()
            check_not_empty(frame, self.options.usd_path, time_code, self.settings.strict)
            writing = self._writer().submit(self._write, path, frame)
            if next_time is not None:
                self._prefetch = (next_time, self._render_ahead(next_time))
            stats = writing.result()
        finite = math.isfinite(time_code) and abs(time_code) < 1e300
        stats.update(path=os.fspath(path), time=time_code if finite else None,
                     wall_ms=round((time.perf_counter() - t0) * 1e3, 3),
                     warnings=list(self.warnings))
        return stats

    @property
    def warnings(self) -> tuple[str, ...]:
        """The warnings of the frame rendered last: prims skipped, material values clamped
        (each also logged once when its prim is read)."""
        return self.pipeline.warnings

    def record(self, times=None):
        """Render and write ``times`` (default: the options' frames) in order, each
        frame's write overlapping the next one's rendering; yields each frame's stats."""
        times = list(self.times() if times is None else times)
        for i, t in enumerate(times):
            yield self.render_frame(t, times[i + 1] if i + 1 < len(times) else None)

    def _submit(self, time_code: float):
        return self.pipeline.submit(time_code, self.options.aovs, self.half, self.progress)

    def _render_ahead(self, time_code: float):
        """The next frame's PendingFrame; None when it streams (it renders when asked);
        the exception when it fails (raised when that frame is asked for)."""
        try:
            if self._streams(time_code):
                return None
            return self._submit(time_code)
        except Exception as e:  # noqa: BLE001 (any error belongs to that frame: raised there)
            return e

    def _take_prefetched(self, time_code: float):
        prefetch, self._prefetch = self._prefetch, None
        if prefetch is None or prefetch[1] is None:
            return None
        same = prefetch[0] == time_code or (math.isnan(prefetch[0]) and math.isnan(time_code))
        if isinstance(prefetch[1], Exception):
            if same:
                raise prefetch[1]
            return None
        if same:
            return prefetch[1]
        prefetch[1].result()   # another frame was asked for: drop it (frees its readback)
        return None

    def _write(self, path: str, frame) -> dict:
        from .io.images import write_image
        write_image(path, frame, self.settings.exr_type, self.settings.exr_compression)
        return dict(frame.stats)

    def _streams(self, time_code: float) -> bool:
        """Frames beyond one target's budget stream to an EXR band by band (8-bit formats
        are written whole)."""
        from .io.images import image_format
        return not image_format(self.options.output_pattern).eight_bit and \
            self.pipeline.streams(time_code, self.options.aovs, self.half)

    def _write_banded(self, path: str, time_code: float) -> dict:
        from .io.exr_stream import write_exr_bands
        banded = self.pipeline.render_bands(time_code, self.options.aovs, self.half,
                                            self.progress)
        write_exr_bands(path, banded, {a: AOV_CHANNELS[a] for a in self.options.aovs},
                        self.settings.exr_type, self.settings.exr_compression)
        return dict(banded.stats)

    def _writer(self) -> ThreadPoolExecutor:
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hdjade-exr")
        return self._pool

    def close(self):
        try:
            prefetch, self._prefetch = self._prefetch, None
            if prefetch is not None and hasattr(prefetch[1], "result"):
                prefetch[1].result()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None
            self.pipeline.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def time_label(time_code: float) -> str:
    """"time 12", "default time" (NaN) or "earliest time" (USD's EarliestTime)."""
    if math.isnan(time_code):
        return "default time"
    return "earliest time" if abs(time_code) >= 1e300 else f"time {time_code:g}"


def check_not_empty(frame, usd_path: str, time_code: float, strict: bool):
    """usdrecord writes an empty image silently; we say so (and fail under strict): a
    frame whose alpha is 0 everywhere drew nothing — no visible geometry (only over/class
    prims, a mask or purposes that exclude everything) or none in the camera's view."""
    drawn = _drawn(frame.aovs)
    if drawn is None or drawn:
        return
    message = (f"{usd_path}: empty image at {time_label(time_code)}: nothing drawn (no visible geometry for "
               f"the purposes and mask, or none in view of camera {frame.metadata.get('hdjade:camera', '?')})")
    if strict:
        raise EmptyRenderError(message)
    log.warning(message)


def _drawn(aovs) -> bool | None:
    """Whether anything was drawn, from the AOVs this frame has: colour's alpha, else the
    primId AOV (−1 where nothing is), else None (these AOVs cannot tell)."""
    if "color" in aovs:
        return bool(aovs["color"][..., 3].max() > 0.0)
    if "primId" in aovs:
        return bool(aovs["primId"].max() >= 0.0)
    return None


def _settings_camera(options: RecordOptions, stage) -> str | None:
    if not options.render_settings_prim:
        return None
    from .usd.render_settings import render_settings_camera
    return render_settings_camera(stage, options.render_settings_prim)


__all__ = [
    "MAX_FRAMES",
    "CameraError",
    "HdJadeError",
    "RecordOptions",
    "Recorder",
    "frame_is_done",
    "output_path",
    "parse_frames",
    "resolve_settings",
]
