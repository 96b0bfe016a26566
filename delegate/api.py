"""The small Python API for scripts and DCC tools (Houdini, Maya, Blender Python).

    import delegate as hdjade
    frame = hdjade.render(stage, time_code=12, aovs=("color", "translucency"))
    hdjade.write_exr("/tmp/f.exr", frame)

    with hdjade.StageRenderer(stage, width=640) as r:     # warm across frames and edits
        for t in range(1, 25):
            frame = r.render(t)

``stage`` may be an in-memory ``Usd.Stage`` (no file needed) or a path. A StageRenderer
listens to ``Usd.Notice.ObjectsChanged``: editing one material input re-syncs that
material only; moving a light re-renders its shadow map but uploads no mesh buffer.
"""

from __future__ import annotations

from .frame import Frame
from .settings import RenderSettings


class StageRenderer:
    """A scene delegate + Renderer kept warm for one stage. Close it (or use ``with``).

    The CLI's Recorder and the service's render server build on it; ``profile`` puts
    per-pass GPU times into ``frame.stats``."""

    def __init__(self, stage, camera: str | None = None, settings: RenderSettings | None = None,
                 ctx=None, profile: bool = False, stage_path: str | None = None, inputs=None,
                 **overrides):
        """``inputs``: an InputPolicy (delegate/usd/inputs.py) for the files the readers
        open (MaterialX documents and what they name); None refuses special files only."""
        from .render.renderer import Renderer
        from .usd.scene_delegate import UsdSceneDelegate
        from .usd.stage import open_stage
        if isinstance(stage, (str, bytes)) or hasattr(stage, "__fspath__"):
            stage_path = stage_path or str(stage)
            stage = open_stage(str(stage))
        settings = settings or RenderSettings()
        if overrides:
            settings = settings.replace(**overrides)
        self.stage = stage
        self.settings = settings.validate()
        self.camera_name = camera
        self.delegate = UsdSceneDelegate(stage, self.settings, stage_path, inputs)
        self.renderer = Renderer(self.settings, ctx=ctx, profile=profile)
        self.warnings: tuple[str, ...] = ()   # the last synced snapshot's (skipped prims,
        self._camera = None                   # clamped material values…)
        self._camera_is_framing = False

    def camera_at(self, time_code: float):
        """The requested camera at this time; a framing camera (no camera on the stage) is
        fixed at the first frame so a sequence does not reframe as objects move."""
        from .usd.camera import find_camera
        if self._camera is not None and self._camera_is_framing:
            return self._camera
        camera = find_camera(self.stage, self.camera_name, self.settings, time_code)
        if self._camera is None:
            prim = self.stage.GetPrimAtPath(camera.prim_path) if camera.prim_path.startswith("/") \
                else None
            self._camera_is_framing = not (prim and prim.IsValid())
        self._camera = camera
        return camera

    def render(self, time_code: float | None = None, aovs=("color",), half: bool = False,
               progress=None) -> Frame:
        """One frame; ``half``: colour-like AOVs as float16 (what a half EXR stores)."""
        return self.submit(time_code, aovs, half, progress).result()

    def submit(self, time_code: float | None = None, aovs=("color",), half: bool = False,
               progress=None):
        """Render and queue the readback: a PendingFrame (``result()`` → Frame). Submit
        the next frame before fetching this one to overlap them. ``progress(tiles_done,
        tiles_total)`` after each tile of a frame drawn in tiles (one call otherwise)."""
        snapshot, dirty, camera = self._sync(time_code)
        return self.renderer.submit(snapshot, camera, dirty, aovs, half, progress)

    def render_bands(self, time_code: float | None = None, aovs=("color",), half: bool = False,
                     progress=None):
        """A frame too big to hold whole, as a BandedFrame (iterate: bands, top first)."""
        snapshot, dirty, camera = self._sync(time_code)
        return self.renderer.render_bands(snapshot, camera, dirty, aovs, half, progress)

    def streams(self, time_code: float | None = None, aovs=("color",), half: bool = False) -> bool:
        """True when the frame at this time must be streamed (``render_bands``)."""
        return self.renderer.streams(self.camera_at(_time(time_code)), aovs, half)

    def _sync(self, time_code):
        t = _time(time_code)
        snapshot, dirty = self.delegate.sync(t)
        self.warnings = snapshot.warnings
        return snapshot, dirty, self.camera_at(t)

    def close(self):
        self.renderer.close()
        self.delegate.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _time(time_code: float | None) -> float:
    from pxr import Usd
    return Usd.TimeCode.Default().GetValue() if time_code is None else float(time_code)


def render(stage, time_code: float | None = None, camera: str | None = None, aovs=("color",),
           settings: RenderSettings | None = None, **overrides) -> Frame:
    """Render one frame of a stage (object or path) to arrays: ``Frame.aovs[name]``."""
    with StageRenderer(stage, camera, settings, **overrides) as r:
        return r.render(time_code, aovs)
