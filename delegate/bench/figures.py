"""Scanned figures at the sizes users render them: the Stanford bunny 10 cm tall and the
dragon 15 cm long, each written as the ``.usda`` a user would author (``figure_stage``)
and read back through the delegate's USD path for both renderers (``figure_case``).

Only the largest shell of a scan is kept, holes are closed by fans, and the shell is
centred and scaled uniformly — never deformed. Protocol and results: docs/accuracy.md."""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

IMAGE_SIZE = 256                  # pixels (square)
IRRADIANCE = 3.0                  # W/m² of the normalized DistantLight
LIGHT_ANGLES = {"front": 27.0, "back": 133.0}   # degrees between light and view direction
MATERIALS = ("skin1", "ketchup", "marble")
USER_IOR = 1.3
USER_DIFFUSE = (0.8, 0.8, 0.8)    # the diffuseColor of the README's example material
FRAME_MARGIN = 1.10               # field of view = 1.1 × the figure's projected half-size
CAMERA_DISTANCE = 3.0             # eye distance in largest extents (mild perspective)
FOCAL_MM = 50.0                   # USD lens values (tenths of a scene unit); only the ratio
                                  # focal / aperture matters for the frame
REFERENCE_SPP = 4096
MATERIAL_PATH = "/World/Looks/Translucent"
SHADER_NAME = "Translucent"
CAMERA_PATH = "/World/main_cam"
FIGURE_CACHE = Path(os.environ.get("HDJADE_FIGURE_CACHE",
                                   Path.home() / ".cache" / "hdjade" / "figures"))


@dataclass(frozen=True)
class Figure:
    asset: str                    # under ../shared/assets
    size_m: float                 # largest extent, metres
    meters_per_unit: float

    @property
    def size_units(self) -> float:
        return self.size_m / self.meters_per_unit


FIGURES = {
    "bunny": Figure("stanford_bunny/bun_zipper.ply", 0.10, 0.1),
    "dragon": Figure("stanford_dragon_res3/dragon_vrip_res3.ply", 0.15, 0.01),
}


def figure_asset_path(name: str) -> Path:
    from .speed import shared_assets_dir
    return shared_assets_dir() / FIGURES[name].asset


def available_figures() -> tuple[str, ...]:
    return tuple(n for n in FIGURES if figure_asset_path(n).is_file())


@functools.cache
def figure_mesh(name: str):
    """The figure's largest shell, holes closed, centred at the origin, its largest extent
    ``size_units``. Cached: callers must not modify the returned trimesh."""
    import trimesh

    from .scenes import fill_holes_fan
    if name not in FIGURES:
        raise KeyError(f"unknown figure {name!r} (known: {', '.join(FIGURES)})")
    path = figure_asset_path(name)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: figure asset not found (../shared/assets)")
    tm = largest_shell(trimesh.load(str(path), force="mesh", process=True))
    tm = fill_holes_fan(tm)
    tm = trimesh.Trimesh(tm.vertices, tm.faces, process=True)   # merge, fresh normals
    tm.apply_translation(-tm.bounds.mean(axis=0))
    tm.apply_scale(FIGURES[name].size_units / float(np.max(tm.extents)))
    return tm


def largest_shell(tm):
    """The shell with the most faces: connected components of faces joined across
    manifold edges (an edge of exactly two faces), so floaters that touch the body only
    at a non-manifold edge or vertex are separate shells."""
    import trimesh
    faces = np.asarray(tm.faces)
    comps = trimesh.graph.connected_components(trimesh.graph.face_adjacency(faces),
                                               nodes=np.arange(len(faces)))
    keep = faces[max(comps, key=len)]
    used, inverse = np.unique(keep, return_inverse=True)
    return trimesh.Trimesh(np.asarray(tm.vertices)[used], inverse.reshape(-1, 3),
                           process=False)


def to_light_at(angle_deg: float) -> np.ndarray:
    """Unit vector towards a light ``angle_deg`` from the view direction (+Z), about +Y."""
    a = np.radians(angle_deg)
    return np.array([np.sin(a), 0.0, np.cos(a)])


def framing(points: np.ndarray, distance: float, margin: float = FRAME_MARGIN):
    """(eye, tan of the half field) of a square-aperture camera on +Z at ``distance``
    from the origin, looking at it, that sees every point with ``margin``."""
    p = np.asarray(points, np.float64)
    depth = distance - p[:, 2]
    return np.array([0.0, 0.0, distance]), margin * float(np.max(np.abs(p[:, :2]) / depth[:, None]))


def author_user_stage(path: Path, mesh, meters_per_unit: float, preset: str, to_light,
                      eye, tan_half: float, color_source: str | None = None,
                      prim_name: str = "figure") -> Path:
    """Write the stage a user would author: ``mesh`` (a trimesh, scene units) with the
    preset's σ at ior 1.3 and diffuseColor 0.8, one DistantLight towards ``to_light``,
    and ``/World/main_cam`` at ``eye`` looking at the origin with a square aperture."""
    from .. import scenes
    stage = new_user_stage(path, meters_per_unit)
    author_figure(stage, f"/World/{prim_name}", mesh, preset, MATERIAL_PATH, color_source)
    scenes.distant_light(stage, "/World/key_light", to_light, IRRADIANCE)
    author_camera(stage, eye, tan_half)
    stage.GetRootLayer().Save()
    return Path(path)


def new_user_stage(path: Path, meters_per_unit: float):
    """A new stage at ``path`` (replacing one there): ``metersPerUnit``, Y up, defaultPrim
    ``/World``."""
    from pxr import Usd, UsdGeom
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage


def author_figure(stage, mesh_path: str, mesh, preset: str, material_path: str,
                  color_source: str | None = None):
    """``mesh`` at ``mesh_path`` bound to a JadeTranslucent material at ``material_path``
    as the README shows: the preset's sigmaS/sigmaA (per mm), ior 1.3, diffuseColor 0.8."""
    from pxr import Sdf, UsdShade

    from .. import scenes
    from ..shading.presets import PRESETS
    from ..usd.authoring import author_translucent_material
    scenes.author_mesh(stage, mesh_path, mesh)
    p = PRESETS[preset]
    author_translucent_material(stage, material_path, {
        "sigma_s": p.sigma_s, "sigma_a": p.sigma_a, "ior": USER_IOR,
        "diffuse_color": USER_DIFFUSE}, bind_to=[mesh_path])
    if color_source is not None:
        shader = UsdShade.Shader.Get(stage, f"{material_path}/{SHADER_NAME}")
        shader.CreateInput("colorSource", Sdf.ValueTypeNames.Token).Set(color_source)


def author_camera(stage, eye, tan_half: float):
    """``/World/main_cam`` at ``eye`` looking at the origin, square aperture of half-field
    tangent ``tan_half``."""
    from .. import scenes
    aperture = 2.0 * tan_half * FOCAL_MM
    scenes.camera(stage, eye, [0, 0, 0], focal_mm=FOCAL_MM, aperture_mm=(aperture, aperture),
                  path=CAMERA_PATH)


def figure_stage(name: str, material: str, light: str, path,
                 color_source: str | None = None) -> Path:
    """Write figure ``name`` under ``light`` ("front" | "back") with ``material`` to
    ``path`` (a .usda file); see the module docstring."""
    fig = FIGURES[name]
    tm = figure_mesh(name)
    eye, tan_half = framing(tm.vertices, CAMERA_DISTANCE * fig.size_units)
    return author_user_stage(path, tm, fig.meters_per_unit, material,
                             to_light_at(LIGHT_ANGLES[light]), eye, tan_half, color_source,
                             prim_name=name)


def read_user_stage(stage_path: Path, size: int = IMAGE_SIZE):
    """(snapshot, camera, light) of a written stage, read by the delegate's own USD path
    (as ``api.StageRenderer`` reads it)."""
    from pxr import Usd

    from ..settings import RenderSettings
    from ..usd.camera import find_camera
    from ..usd.scene_delegate import UsdSceneDelegate
    from ..usd.stage import open_stage
    settings = RenderSettings(width=size, height=size)
    stage = open_stage(str(stage_path))
    delegate = UsdSceneDelegate(stage, settings, str(stage_path))
    try:
        snapshot, _ = delegate.sync(Usd.TimeCode.Default())
    finally:
        delegate.close()
    camera = find_camera(stage, CAMERA_PATH, settings)
    return snapshot, camera, snapshot.lights[0]


def case_id(name: str, light: str, material: str, color_source: str | None = None) -> str:
    return "_".join([name, light, material] + ([color_source] if color_source else []))


def figure_case(name: str, light: str, material: str, color_source: str | None = None,
                cache_dir=None):
    """(stage_path, snapshot, camera, light_data) of one figure case; the stage is written
    to ``cache_dir`` (default ``~/.cache/hdjade/figures`` or $HDJADE_FIGURE_CACHE)."""
    folder = Path(cache_dir or FIGURE_CACHE)
    stage_path = figure_stage(name, material, light,
                              folder / f"{case_id(name, light, material, color_source)}.usda",
                              color_source)
    snapshot, camera, light_data = read_user_stage(stage_path)
    return stage_path, snapshot, camera, light_data


# media whose single-scattering albedo exceeds this scatter ~1/(1−ϖ) > 100 times before
# they are absorbed: their paths are not cut at 1024 interactions (the size sweep measured a
# 46% green loss for a 20 mm marble sphere at 1024); Russian roulette keeps them unbiased
LONG_PATH_ALBEDO = 0.99
LONG_PATH_DEPTH = 65536
# the key light's angular diameter (degrees) in the rough-boundary references: small
# enough to cast the same shadows, large enough for BSDF sampling through GGX α 0.1 to
# find it (a delta light there is all fireflies: noise relMSE 79 at 8 spp)
ROUGH_SUN_ANGLE = 5.0


def reference_scene(snapshot, camera, boundary: str = "null", size: int = IMAGE_SIZE):
    """The Mitsuba scene of a snapshot (Mitsuba splits large spp into passes itself). A
    rough boundary sees the key light as a ROUGH_SUN_ANGLE sun disk (ExportOptions)."""
    from ..reference.mitsuba_export import ExportOptions, export_scene
    albedo = [np.max(np.asarray(m.translucent.sigma_s) / (np.asarray(m.translucent.sigma_s)
                                                        + m.translucent.sigma_a))
              for m in snapshot.materials.values() if m.translucent is not None]
    depth = LONG_PATH_DEPTH if albedo and max(albedo) > LONG_PATH_ALBEDO else \
        ExportOptions.max_depth
    sun = ROUGH_SUN_ANGLE if boundary == "roughdielectric" else 0.0
    options = ExportOptions(boundary=boundary, max_depth=depth, sun_angle=sun)
    return export_scene(snapshot, camera, size, size, options)


# Figure references live in the repository (half-float EXR, ~0.5 MB each): at ≥ 4096 spp
# they take 10 min – 2 h each on 2 cores, more than a user cache survives on a CI machine.
# A render in progress keeps its running sums in <key>.partial.exr beside them and resumes.
FIGURE_REFERENCES = Path(__file__).resolve().parents[2] / "scenes" / "reference" / "figure_refs"
CHUNK_SPP = 256


def figure_reference(name: str, light: str, material: str, spp: int = REFERENCE_SPP,
                     boundary: str = "null", cache_dir=None, allow_render: bool = True,
                     refresh: bool = False, partial: bool = False):
    """The Mitsuba ``volpathmis`` reference (isotropic phase) of a figure case, from
    ``cache_dir`` (default :data:`FIGURE_REFERENCES`), rendered there in resumable chunks of
    :data:`CHUNK_SPP` when missing. ``partial``: without rendering, a render in progress
    serves at the samples it has (its ``spp`` says how many)."""
    from ..reference.render import render_reference
    _, snapshot, camera, _ = figure_case(name, light, material)
    return render_reference(reference_scene(snapshot, camera, boundary), spp,
                            cache_dir or FIGURE_REFERENCES, refresh, allow_render,
                            chunk_spp=CHUNK_SPP, pixel_type="half", partial=partial)


# the order the references are rendered in (make_references.py --figures)
_BACK_FRONT = ("back", "front")
REFERENCE_ORDER = tuple(
    [("bunny", light, "skin1", "null") for light in _BACK_FRONT]
    + [("dragon", light, "skin1", "null") for light in _BACK_FRONT]
    + [("bunny", light, m, "null") for m in ("ketchup", "marble") for light in _BACK_FRONT]
    + [("dragon", light, m, "null") for m in ("ketchup", "marble") for light in _BACK_FRONT]
    + [("bunny", light, "skin1", "roughdielectric") for light in _BACK_FRONT])


def all_cases() -> list[tuple[str, str, str]]:
    return [(n, light, m) for n in FIGURES for light in LIGHT_ANGLES for m in MATERIALS]
