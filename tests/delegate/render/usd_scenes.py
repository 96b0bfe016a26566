"""In-memory USD stages for end-to-end renderer tests (authored with delegate.scenes)."""

import numpy as np
import trimesh
from pxr import Usd, UsdGeom

from delegate import scenes
from delegate.settings import RenderSettings
from delegate.usd.authoring import author_translucent_material


def new_stage(meters_per_unit=0.01):
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.Xform.Define(stage, "/World")
    return stage


def add_sphere(stage, path="/World/sphere", radius=1.0, centre=(0, 0, 0), subdivisions=5):
    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    xf = np.eye(4)
    xf[:3, 3] = centre
    return scenes._mesh(stage, path, tm, xf)


def add_translucent(stage, prim_path, preset="marble", material_path=None, **overrides):
    import dataclasses

    from delegate.shading.presets import resolve_preset
    preset_obj = dataclasses.replace(resolve_preset(preset), **overrides) if overrides else preset
    return author_translucent_material(stage, material_path or f"/World/Looks/{prim_path.split('/')[-1]}",
                                       preset_obj, bind_to=[prim_path])


def add_opaque(stage, prim_path, color=(0.8, 0.8, 0.8)):
    mat = scenes.preview_material(stage, f"/World/Looks/{prim_path.split('/')[-1]}_opaque", color)
    scenes._bind(stage, prim_path, mat)
    return mat


def render(stage, settings: RenderSettings, camera_path="/World/main_cam", aovs=("color",),
           ctx=None, time=0.0):
    from delegate.render.renderer import Renderer
    from delegate.usd.camera import find_camera
    from delegate.usd.scene_delegate import UsdSceneDelegate
    delegate = UsdSceneDelegate(stage, settings, "<memory>")
    renderer = Renderer(settings, ctx=ctx)
    try:
        snapshot, dirty = delegate.sync(time)
        camera = find_camera(stage, camera_path, settings, time)
        return renderer.render(snapshot, camera, dirty, aovs)
    finally:
        renderer.close()
        delegate.close()
