"""The look-dev acceptance suite: scenes authored the way users author look-dev and shot
scenes, each scored against a committed Mitsuba reference (``hdjade bench accuracy
--looks``; scoring in ``look_score.py``, table in ``look_report.py``).

The base is the figure suite's back-lit bunny (``figures.py``: the Stanford bunny, largest
extent 10 cm, ``metersPerUnit`` 0.1, one JadeTranslucent material from a preset as the
README shows — sigmaS/sigmaA per mm, ior 1.3, diffuseColor 0.8 — the same camera framing
and 256² image). Every case varies one thing from it: the light (local lights, domes), the
set (a floor, a corner), a second object, the medium, or the figure's size (through
``metersPerUnit``; σ stays per mm as authored). Light powers put the lit figure's pixels
around 0.2–1.0 like the figure suite's (E ≈ 3 W/m² at the figure's centre).

Each case is a real ``.usda`` file (:func:`look_stage`) that our renderer and the
reference both read through the delegate's USD path (:func:`look_case`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import figures as F
from . import look_stage as L

BASE_MEDIUM = "skin1"
BASE_FIGURE = "bunny"
COMPANION_MEDIUM = "marble"        # the sphere beside the figure in ``pair_sphere``
COMPANION_RADIUS = 0.3             # scene units (3 cm)
PAIR_OFFSET = (-0.45, 0.55)        # x of the figure and of the sphere, scene units
WALL_BEHIND = 1.2                  # scene units from the figure's centre to the wall
FLOOR_LIGHT_ELEVATION = 30.0       # degrees: the back light raised so it lights the floor
REFERENCE_SPP = 512
LOOK_CACHE = Path(os.environ.get("HDJADE_LOOK_CACHE",
                                 Path.home() / ".cache" / "hdjade" / "looks"))
LOOK_REFERENCES = F.FIGURE_REFERENCES.parent / "look_refs"
GROUPS = ("local", "dome", "set", "pair", "medium", "size")


@dataclass(frozen=True)
class Light:
    """One light of a case: ``kind`` names a :data:`LIGHT_AUTHORS` entry, ``params`` its
    keyword arguments (positions as (azimuth°, elevation°, distance) for :func:`L.orbit`)."""

    kind: str
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LookCase:
    name: str
    what: str                              # one line for the report
    group: str                             # GROUPS
    lights: tuple[Light, ...]
    medium: str = BASE_MEDIUM
    size_m: float = 0.10                   # the figure's largest extent
    floor: bool = False
    wall: bool = False
    companion: str | None = None           # medium of a sphere beside the figure
    spp: int = REFERENCE_SPP

    @property
    def meters_per_unit(self) -> float:
        return self.size_m / F.FIGURES[BASE_FIGURE].size_units

    @property
    def is_dome(self) -> bool:
        return any(light.kind == "dome" for light in self.lights)


def _distant(stage, path, to_light, irradiance=F.IRRADIANCE):
    from .. import scenes
    return scenes.distant_light(stage, path, to_light, irradiance)


def _positioned(author):
    def build(stage, path, at, **kw):
        return author(stage, path, L.orbit(*at), **kw)
    return build


LIGHT_AUTHORS = {
    "distant": _distant,
    "sphere": _positioned(L.sphere_light),
    "rect": _positioned(L.rect_light),
    "disk": _positioned(L.disk_light),
    "spot": _positioned(L.spot_light),
    "dome": L.dome_light,
}

BACK = Light("distant", {"to_light": tuple(F.to_light_at(F.LIGHT_ANGLES["back"]))})
# normalized sphere light: J = intensity/4, so E = intensity / (4 d²) at the figure
SPHERE_KEY = Light("sphere", {"at": (35.0, 30.0, 2.5), "radius": 0.25, "intensity": 75.0})
SKY = "sky"                                # dome texture placeholder → sky.sky_path()


def _cases() -> dict[str, LookCase]:
    raised_back = Light("distant", {"to_light": tuple(L.orbit(F.LIGHT_ANGLES["back"],
                                                             FLOOR_LIGHT_ELEVATION, 1.0))})
    cases = [
        LookCase("sphere_back", "SphereLight r 2 cm behind the figure (133°, 15° up, 20 cm)",
                 "local", (Light("sphere", {"at": (133.0, 15.0, 2.0), "radius": 0.2,
                                            "intensity": 48.0}),)),
        LookCase("sphere_key", "SphereLight r 2.5 cm key, front right (35°, 30° up, 25 cm)",
                 "local", (SPHERE_KEY,)),
        LookCase("rect_key", "RectLight 20×15 cm soft box, front left (−40°, 25° up, 30 cm)",
                 "local", (Light("rect", {"at": (-40.0, 25.0, 3.0), "width": 2.0,
                                          "height": 1.5, "intensity": 27.0}),)),
        LookCase("disk_top_scaled", "DiskLight r 2.5 cm under xformOp:scale 2 (world r 5 cm), "
                 "top side (90°, 60° up, 20 cm)", "local",
                 (Light("disk", {"at": (90.0, 60.0, 2.0), "radius": 0.25, "intensity": 12.0,
                                 "scale": 2.0}),)),
        LookCase("spot_key", "point light + ShapingAPI cone 8° (hard), a pin spot whose edge "
                 "crosses the figure (30°, 40° up, 30 cm)", "local",
                 (Light("spot", {"at": (30.0, 40.0, 3.0), "cone_deg": 8.0,
                                 "intensity": 27.0}),)),
        LookCase("dome_white", "constant white DomeLight alone (L = 1)", "dome",
                 (Light("dome", {"intensity": 1.0}),)),
        LookCase("dome_sky", "procedural sky HDRI alone (sun 35° up), dome turned 120° about Y",
                 "dome", (Light("dome", {"intensity": 1.0, "texture": SKY,
                                         "rotate_y_deg": 120.0}),)),
        LookCase("dome_key", "white DomeLight (L = 0.25) + distant key (27°, E = 2.5)", "dome",
                 (Light("dome", {"intensity": 0.25}),
                  Light("distant", {"to_light": tuple(F.to_light_at(F.LIGHT_ANGLES["front"])),
                                    "irradiance": 2.5}))),
        LookCase("floor_back", "back light raised 30° + grey Lambert floor (40×40, 0.5)", "set",
                 (raised_back,), floor=True),
        LookCase("corner_sphere", "the sphere key + grey floor and wall (a corner)", "set",
                 (SPHERE_KEY,), floor=True, wall=True),
        LookCase("pair_sphere", f"the figure + a {COMPANION_MEDIUM} sphere r 3 cm beside it, "
                 "under the sphere key", "pair", (SPHERE_KEY,), companion=COMPANION_MEDIUM),
    ]
    media = ("skin1", "skin2", "marble", "ketchup", "chicken1", "chicken2", "potato",
             "wholemilk", "apple", "cream")
    # medium_skin1/marble/ketchup are the figure suite's bunny/back cases: same stage,
    # same reference key, so its 4096-spp references serve them
    cases += [LookCase(f"medium_{m}", f"{m} under the back light", "medium", (BACK,), medium=m,
                       spp=F.REFERENCE_SPP if m in F.MATERIALS else REFERENCE_SPP)
              for m in media]
    cases += [LookCase(f"size_{label}", f"skin1 bunny {label} across, back light", "size",
                       (BACK,), size_m=size)
              for label, size in (("3cm", 0.03), ("30cm", 0.30), ("1m", 1.0))]
    return {c.name: c for c in cases}


LOOK_CASES: dict[str, LookCase] = _cases()
# the order references are rendered in (make_references.py --looks): most telling first
REFERENCE_ORDER = ("sphere_back", "dome_white", "floor_back", "size_3cm", "medium_chicken1",
                   "medium_potato", "size_30cm") + tuple(
    n for n in LOOK_CASES if n not in ("sphere_back", "dome_white", "floor_back", "size_3cm",
                                       "medium_chicken1", "medium_potato", "size_30cm"))


def look_case_named(name: str) -> LookCase:
    try:
        return LOOK_CASES[name]
    except KeyError:
        raise KeyError(f"unknown look case {name!r} (known: {', '.join(LOOK_CASES)})") from None


def figure_placement(case: LookCase) -> np.ndarray:
    """world_from_object of the figure (moved aside when a companion stands beside it)."""
    m = np.eye(4)
    if case.companion:
        m[0, 3] = PAIR_OFFSET[0]
    return m


def companion_centre(case: LookCase) -> np.ndarray:
    ground = float(F.figure_mesh(BASE_FIGURE).bounds[0, 1])
    return np.array([PAIR_OFFSET[1], ground + COMPANION_RADIUS, 0.0])


def framed_points(case: LookCase) -> np.ndarray:
    """The world points the camera must frame: every translucent object's."""
    import trimesh
    tm = F.figure_mesh(BASE_FIGURE)
    pts = [tm.vertices + figure_placement(case)[:3, 3]]
    if case.companion:
        ball = trimesh.creation.icosphere(subdivisions=3, radius=COMPANION_RADIUS)
        pts.append(ball.vertices + companion_centre(case))
    return np.concatenate(pts)


def look_stage(name: str, path) -> Path:
    """Write look case ``name`` to ``path`` (a .usda file); see the module docstring."""
    from pxr import Gf, UsdGeom

    from .sky import sky_path
    case = look_case_named(name)
    tm = F.figure_mesh(BASE_FIGURE)
    stage = F.new_user_stage(path, case.meters_per_unit)
    figure_path = f"/World/{BASE_FIGURE}"
    F.author_figure(stage, figure_path, tm, case.medium, F.MATERIAL_PATH)
    if case.companion:
        UsdGeom.Xformable(stage.GetPrimAtPath(figure_path)).AddTranslateOp().Set(
            Gf.Vec3d(*figure_placement(case)[:3, 3]))
        _author_companion(stage, case)
    ground = float(tm.bounds[0, 1])
    if case.floor or case.wall:
        grey = L.lambert_material(stage, "/World/Looks/Grey")
        if case.floor:
            L.floor(stage, "/World/floor", ground, grey)
        if case.wall:
            L.wall(stage, "/World/wall", -WALL_BEHIND, ground, grey)
    for i, light in enumerate(case.lights):
        params = dict(light.params)
        if params.get("texture") == SKY:
            params["texture"] = str(sky_path())
        LIGHT_AUTHORS[light.kind](stage, f"/World/{light.kind}_light_{i}", **params)
    eye, tan_half = F.framing(framed_points(case), F.CAMERA_DISTANCE * F.FIGURES[BASE_FIGURE]
                              .size_units)
    F.author_camera(stage, eye, tan_half)
    stage.GetRootLayer().Save()
    return Path(path)


def _author_companion(stage, case: LookCase):
    from pxr import Gf, UsdGeom

    from ..shading.presets import PRESETS
    from ..usd.authoring import author_translucent_material
    sphere = UsdGeom.Sphere.Define(stage, "/World/sphere")
    sphere.CreateRadiusAttr(COMPANION_RADIUS)
    UsdGeom.Xformable(sphere.GetPrim()).AddTranslateOp().Set(Gf.Vec3d(*companion_centre(case)))
    p = PRESETS[case.companion]
    author_translucent_material(stage, "/World/Looks/Companion", {
        "sigma_s": p.sigma_s, "sigma_a": p.sigma_a, "ior": F.USER_IOR,
        "diffuse_color": F.USER_DIFFUSE}, bind_to=["/World/sphere"])


def look_case(name: str, cache_dir=None):
    """(stage_path, snapshot, camera) of one look case; the stage is written to
    ``cache_dir`` (default ``~/.cache/hdjade/looks`` or $HDJADE_LOOK_CACHE)."""
    stage_path = look_stage(name, Path(cache_dir or LOOK_CACHE) / f"{name}.usda")
    snapshot, camera, _ = F.read_user_stage(stage_path)
    return stage_path, snapshot, camera


def translucent_prims(snapshot) -> tuple[str, ...]:
    """Prim paths of the snapshot's translucent meshes (the figure pixels' owners)."""
    return tuple(m.prim_path for m in snapshot.meshes
                 if (mat := snapshot.material_of(m)) is not None and mat.is_translucent)


def look_reference(name: str, spp: int | None = None, cache_dir=None,
                   allow_render: bool = True, refresh: bool = False, partial: bool = False):
    """The Mitsuba reference of a look case (``figures.reference_scene``: volpathmis,
    isotropic phase, null boundary, long paths for high-albedo media) at the case's spp,
    from ``cache_dir`` (default :data:`LOOK_REFERENCES`; the figure suite's references are
    read too), rendered there in resumable chunks when missing and allowed."""
    from ..reference.render import MissingReference, render_reference
    case = look_case_named(name)
    spp = spp or case.spp
    _, snapshot, camera = look_case(name)
    scene = F.reference_scene(snapshot, camera)
    folder = Path(cache_dir or LOOK_REFERENCES)
    if not refresh and cache_dir is None:
        try:
            return render_reference(scene, spp, F.FIGURE_REFERENCES, allow_render=False)
        except MissingReference:
            pass
    try:
        return render_reference(scene, spp, folder, refresh, allow_render,
                                chunk_spp=F.CHUNK_SPP, pixel_type="half", partial=partial)
    except MissingReference as e:
        raise MissingReference(f"{name}: {e} — render it with `python scenes/reference/"
                               f"make_references.py --looks --cases {name}`") from e
