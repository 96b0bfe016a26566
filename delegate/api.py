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

from .render.frame import Frame
from .settings import RenderSettings


class StageRenderer:
    """A scene delegate + Renderer kept warm for one stage. Close it (or use ``with``)."""

    def __init__(self, stage, camera: str | None = None, settings: RenderSettings | None = None,
                 ctx=None, **overrides):
        from .render.renderer import Renderer
        from .usd.scene_delegate import UsdSceneDelegate
        from .usd.stage import open_stage
        if isinstance(stage, (str, bytes)) or hasattr(stage, "__fspath__"):
            stage = open_stage(str(stage))
        settings = settings or RenderSettings()
        if overrides:
            settings = settings.replace(**overrides)
        self.stage = stage
        self.settings = settings.validate()
        self.camera_name = camera
        self.delegate = UsdSceneDelegate(stage, self.settings)
        self.renderer = Renderer(self.settings, ctx=ctx)

    def render(self, time_code: float | None = None, aovs=("color",)) -> Frame:
        from pxr import Usd

        from .usd.camera import find_camera
        t = Usd.TimeCode.Default().GetValue() if time_code is None else float(time_code)
        snapshot, dirty = self.delegate.sync(t)
        camera = find_camera(self.stage, self.camera_name, self.settings, t)
        return self.renderer.render(snapshot, camera, dirty, aovs)

    def close(self):
        self.renderer.close()
        self.delegate.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render(stage, time_code: float | None = None, camera: str | None = None, aovs=("color",),
           settings: RenderSettings | None = None, **overrides) -> Frame:
    """Render one frame of a stage (object or path) to arrays: ``Frame.aovs[name]``."""
    with StageRenderer(stage, camera, settings, **overrides) as r:
        return r.render(time_code, aovs)
