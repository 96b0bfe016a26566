"""The light registry (GL-free, pxr-free): one entry per light type drives its reader, its
shadow layout, its uniform packing, its GLSL sample function and that function's numpy
twin. Adding a light type is one entry here plus its ``glsl/include/light_<glsl>.glsl``;
a new type may name itself with a plain string, so the snapshot needs no edit.
An entry's parts: docs/design.md § delegate/lighting/kinds.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..snapshot import LightData, LightType
from . import mitsuba as mi


@dataclass(frozen=True)
class LightScale:
    """The lengths of a light's transformed axes: UsdLux sizes scale with the transform."""
    x: float = 1.0
    y: float = 1.0
    z: float = 1.0

    @classmethod
    def of(cls, world_from_light) -> LightScale:
        m = np.asarray(world_from_light, float)[:3, :3]
        return cls(*(float(v) for v in np.linalg.norm(m, axis=0)))

    @property
    def radius(self) -> float:          # a sphere's: the geometric mean of the three
        return (self.x * self.y * self.z) ** (1.0 / 3.0)

    @property
    def disk(self) -> float:            # a disk's (in the XY plane)
        return (self.x * self.y) ** 0.5


@dataclass(frozen=True)
class LightKind:
    light_type: LightType | str
    glsl: str                          # LIGHT_<GLSL> and include/light_<glsl>.glsl
    shadow_faces: int                  # 1 orthographic, 6 cube faces, 0 none
    pack: Callable                     # LightData → (axis, power)
    sample: Callable                   # (LightData, x (N, 3)) → (to_light, irradiance)
    usd_type: str | None = None
    inputs: dict = field(default_factory=dict)     # attribute → default
    derive: Callable | None = None     # (values, L, normalize, scale) → LightData fields
    help: str = ""
    ambient: bool = False              # lights every surface through the SH ambient term
    size: Callable = lambda light: (0.0, 0.0)   # (tan α of a directional source, a local
                                       # source's radius): how soft its shadows are
    mitsuba: Callable | None = None    # (LightData, sun_angle, images) → Mitsuba dict
    shape: Callable = lambda light: (0.0, 0.0, 0.0, 0.0)   # ``u_light_shape``: an area
                                       # light's (X axis × half width, half height)

    @property
    def include(self) -> str:
        return f"include/light_{self.glsl}.glsl"

    @property
    def directional(self) -> bool:
        return self.shadow_faces == 1


# --- readers: UsdLux inputs → LightData fields ---------------------------------------
def _distant_fields(values, L, normalize, scale) -> dict:
    """θ = angular diameter: E = L·π·sin²(θ/2); normalize: E = the authored L."""
    angle = float(values["inputs:angle"])
    solid = math.pi * math.sin(math.radians(angle) / 2.0) ** 2
    if solid <= 0.0:
        return {"radiance": L, "irradiance": L, "angle": angle}
    if normalize:
        return {"radiance": L / solid, "irradiance": L, "angle": angle}
    return {"radiance": L, "irradiance": L * solid, "angle": angle}


def _area(L, normalize, emitting_area: float, projected_area: float, **size) -> dict:
    """``J = L · projected_area`` with L ÷ emitting_area under normalize."""
    if normalize and emitting_area > 0.0:
        L = L / emitting_area
    return {"radiance": L, "intensity": L * projected_area, **size}


def _sphere_fields(values, L, normalize, scale) -> dict:
    """radius 0 or treatAsPoint: a point of intensity J = L; else J = L·πr²."""
    r = float(values["inputs:radius"]) * scale.radius
    if r <= 0.0 or bool(values["treatAsPoint"]):
        return {"radiance": L, "intensity": L, "radius": 0.0}
    return _area(L, normalize, 4.0 * math.pi * r * r, math.pi * r * r, radius=r)


def _rect_fields(values, L, normalize, scale) -> dict:
    w = float(values["inputs:width"]) * scale.x
    h = float(values["inputs:height"]) * scale.y
    return _area(L, normalize, w * h, w * h, width=w, height=h)


def _disk_fields(values, L, normalize, scale) -> dict:
    r = float(values["inputs:radius"]) * scale.disk
    return _area(L, normalize, math.pi * r * r, math.pi * r * r, radius=r)


# --- uniform packing and numpy twins of the GLSL sample functions ---------------------
def _directional_pack(light: LightData):
    return light.to_light, light.irradiance


def _local_pack(light: LightData):
    return -light.to_light, light.intensity          # emission axis: the light's −Z


def cone_factor(light: LightData, cos_emit: np.ndarray) -> np.ndarray:
    """ShapingAPI's cone: smoothstep(cos outer, cos inner, cos of the emission angle)."""
    if not light.is_spot:
        return np.ones_like(cos_emit)
    outer, inner = cone_cosines(light)
    t = np.clip((cos_emit - outer) / (inner - outer), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def cone_cosines(light: LightData) -> tuple[float, float]:
    """(cos outer, cos inner) of the cone (``u_light_cone``; inner > outer)."""
    angle = min(light.cone_angle, 180.0)
    outer = float(np.cos(np.radians(angle)))
    inner = float(np.cos(np.radians(angle * (1.0 - light.cone_softness))))
    return outer, (min(inner, 1.0) if inner > outer else outer + 1e-4)


SOFT_MIN_TAN = 0.02        # a source narrower than ~1.1° keeps the plain PCF (the sun's 0.53°)


def _distant_size(light: LightData):
    return float(np.tan(np.radians(light.angle) / 2.0)), 0.0


def _sphere_size(light: LightData):
    return 0.0, float(light.radius)


def _rect_size(light: LightData):
    return 0.0, float(np.sqrt(light.width * light.height / np.pi))   # the disk of its area


def soft(light: LightData) -> bool:
    """Whether the light's shadows are drawn soft (percentage-closer soft shadows)."""
    tan, radius = kind_of(light).size(light)
    return tan > SOFT_MIN_TAN or radius > 0.0


def _directional_sample(light: LightData, x):
    x = np.atleast_2d(np.asarray(x, float))
    to = np.repeat(np.asarray(light.to_light, float)[None], len(x), axis=0)
    return to, np.repeat(np.asarray(light.irradiance, float)[None], len(x), axis=0)


def _point_sample(light: LightData, x, lobe: bool = False):
    x = np.atleast_2d(np.asarray(x, float))
    v = np.asarray(light.position, float) - x
    r2 = np.maximum((v * v).sum(axis=1), 1e-20)
    to = v / np.sqrt(r2)[:, None]
    cos_emit = to @ light.to_light                   # −to · (−Z axis) … the emission cosine
    emit = np.maximum(cos_emit, 0.0) if lobe else np.ones(len(x))
    emit = emit * cone_factor(light, cos_emit)
    return to, np.asarray(light.intensity, float)[None] * (emit / r2)[:, None]


def _rect_shape(light: LightData):
    x = np.asarray(light.world_from_light, float)[:3, 0]
    return (*(x / max(float(np.linalg.norm(x)), 1e-30) * (light.width / 2.0)),
            light.height / 2.0)


def _disk_shape(light: LightData):
    x = np.asarray(light.world_from_light, float)[:3, 0]
    return (*(x / max(float(np.linalg.norm(x)), 1e-30) * light.radius), light.radius)


DISK_EDGES = 16            # the GLSL's too (include/light_disk.glsl)


def _polygon_edge(a, b):
    """θ·ĝ of one edge (``polygon_edge`` in lights.glsl)."""
    g = np.cross(a, b)
    length = np.linalg.norm(g, axis=1)
    theta = np.arctan2(length, (a * b).sum(axis=1))
    return np.where(length[:, None] > 1e-20,
                    g * (theta / np.maximum(length, 1e-30))[:, None], 0.0)


def _polygon_sample(light: LightData, x, corners, area: float):
    """Lambert's vector irradiance of the emitting polygon (``polygon_sample``)."""
    x = np.atleast_2d(np.asarray(x, float))
    centre = np.asarray(light.position, float)
    c = centre - x
    units = [(p - x) / np.linalg.norm(p - x, axis=1)[:, None] for p in corners]
    f = sum(_polygon_edge(units[k], units[(k + 1) % len(units)]) for k in range(len(units)))
    f = np.where(((f * c).sum(axis=1) < 0.0)[:, None], -f, f)
    norm = np.linalg.norm(f, axis=1)
    v = c / np.linalg.norm(c, axis=1)[:, None]
    to = np.where(norm[:, None] > 0.0, f / np.maximum(norm, 1e-30)[:, None], v)
    axis = -np.asarray(light.to_light, float)        # the emission axis, −Z
    front = ((x - centre) @ axis) > 0.0
    cone = cone_factor(light, -(v @ axis))
    scale = np.where(front, 0.5 * norm / max(area, 1e-20) * cone, 0.0)
    return to, np.asarray(light.intensity, float)[None] * scale[:, None]


def _rect_sample(light: LightData, x):
    ex, hy = np.asarray(_rect_shape(light)[:3]), _rect_shape(light)[3]
    ey = np.cross(np.asarray(light.to_light, float), ex)
    ey = ey / max(float(np.linalg.norm(ey)), 1e-30) * hy
    p = np.asarray(light.position, float)
    corners = [p - ex - ey, p + ex - ey, p + ex + ey, p - ex + ey]
    return _polygon_sample(light, x, corners, 4.0 * float(np.linalg.norm(ex)) * hy)


def _disk_sample(light: LightData, x):
    shape = _disk_shape(light)
    ex, r = np.asarray(shape[:3]), shape[3]
    ey = np.cross(np.asarray(light.to_light, float), ex)
    ey = ey / max(float(np.linalg.norm(ey)), 1e-30) * r
    p = np.asarray(light.position, float)
    a = 2.0 * np.pi * np.arange(DISK_EDGES) / DISK_EDGES
    corners = [p + ex * np.cos(t) + ey * np.sin(t) for t in a]
    area = 0.5 * DISK_EDGES * r * r * np.sin(2.0 * np.pi / DISK_EDGES)
    return _polygon_sample(light, x, corners, area)


# --- CylinderLight: a line of points -------------------------------------------------
CYLINDER_POINTS = 8        # the GLSL's too (include/light_cylinder.glsl)


def _cylinder_fields(values, L, normalize, scale) -> dict:
    """Length along X (scaled by X), radius by the geometric mean of Y and Z; it emits from
    its side (no caps): area 2πr·length, J = L·2r·length seen across the axis."""
    length = float(values["inputs:length"]) * scale.x
    r = float(values["inputs:radius"]) * (scale.y * scale.z) ** 0.5
    return _area(L, normalize, 2.0 * math.pi * r * length, 2.0 * r * length,
                 radius=r, width=length)


def _cylinder_pack(light: LightData):
    """(X axis × half the length, J across the axis)."""
    x = np.asarray(light.world_from_light, float)[:3, 0]
    return x / max(float(np.linalg.norm(x)), 1e-30) * (light.width / 2.0), light.intensity


def _cylinder_size(light: LightData):
    return 0.0, float(max(light.radius, light.width / 2.0))


def _cylinder_sample(light: LightData, x):
    """Σ over the points of J/N·sin θ/r² along each direction d: to_light = Σw·d/|Σw·d|
    and the irradiance |Σw·d|·J/N, so n·to_light·E is the points' unclamped sum exactly."""
    x = np.atleast_2d(np.asarray(x, float))
    half, power = _cylinder_pack(light)
    axis = half / max(float(np.linalg.norm(half)), 1e-30)
    total = np.zeros_like(x)
    for j in range(CYLINDER_POINTS):
        t = (j + 0.5) / CYLINDER_POINTS * 2.0 - 1.0
        v = np.asarray(light.position, float) + half * t - x
        r2 = np.maximum((v * v).sum(axis=1), 1e-20)
        d = v / np.sqrt(r2)[:, None]
        sin_t = np.linalg.norm(np.cross(d, axis), axis=1)
        total += d * (sin_t / r2)[:, None]
    norm = np.linalg.norm(total, axis=1)
    to = np.where(norm[:, None] > 0.0, total / np.maximum(norm, 1e-30)[:, None], 0.0)
    return to, np.asarray(power, float)[None] * (norm / CYLINDER_POINTS)[:, None]


def type_name(light_type: LightType | str) -> str:
    """The registry key of a light type: an enum member's value, or the string itself."""
    return getattr(light_type, "value", light_type)


LIGHT_KINDS: dict[str, LightKind] = {type_name(k.light_type): k for k in (
    LightKind(LightType.DISTANT, "distant", 1, _directional_pack, _directional_sample,
              "DistantLight", {"inputs:angle": 0.53}, _distant_fields,
              "irradiance E along the light's −Z; one orthographic shadow tile",
              size=_distant_size, mitsuba=mi.distant_emitter),
    LightKind(LightType.CAMERA, "distant", 1, _directional_pack, _directional_sample,
              help="the headlight of a stage without lights (a distant light, unshadowed)",
              mitsuba=mi.distant_emitter),
    LightKind(LightType.SPHERE, "sphere", 6, _local_pack, _point_sample, "SphereLight",
              {"inputs:radius": 0.5, "treatAsPoint": False}, _sphere_fields,
              "radiant intensity J = L·πr² from its centre; six shadow faces",
              size=_sphere_size, mitsuba=mi.sphere_emitter),
    LightKind(LightType.RECT, "rect", 6, _local_pack, _rect_sample, "RectLight",
              {"inputs:width": 1.0, "inputs:height": 1.0}, _rect_fields,
              "w × h emitting L along its −Z: the rectangle's exact unoccluded irradiance "
              "(J = L·w·h far away); six shadow faces", size=_rect_size,
              mitsuba=mi.rect_emitter, shape=_rect_shape),
    LightKind(LightType.DISK, "disk", 6, _local_pack, _disk_sample, "DiskLight",
              {"inputs:radius": 0.5}, _disk_fields,
              f"radius r emitting L along its −Z: the unoccluded irradiance of a "
              f"{DISK_EDGES}-gon (J = L·πr² far away); six shadow faces", size=_sphere_size,
              mitsuba=mi.disk_emitter, shape=_disk_shape),
    LightKind(LightType.DOME_SAMPLE, "distant", 1, _directional_pack, _directional_sample,
              help="one cell of a dome's median cut: a shadowed directional light whose "
                   "shadow occludes the dome's SH term and whose capture gives its glow",
              size=lambda light: (float(light.cone_tan), 0.0)),
    LightKind(LightType.DOME, "", 0, _directional_pack, _directional_sample, "DomeLight",
              {"inputs:texture:file": None}, None,
              "radiance from every direction (colour or lat-long image) as 9 SH "
              "coefficients", ambient=True, mitsuba=mi.dome_emitter),
    LightKind("cylinder", "cylinder", 6, _cylinder_pack, _cylinder_sample, "CylinderLight",
              {"inputs:length": 1.0, "inputs:radius": 0.5}, _cylinder_fields,
              f"a line of {CYLINDER_POINTS} points along its X axis, J = L·2r·length across "
              "it (∝ sin θ from the axis); six shadow faces", size=_cylinder_size,
              mitsuba=mi.cylinder_emitter),
)}
USD_LIGHT_TYPES = {k.usd_type: k for k in LIGHT_KINDS.values() if k.usd_type}


def kind_of(light: LightData) -> LightKind:
    return LIGHT_KINDS[type_name(light.light_type)]


def glsl_kinds() -> dict[str, int]:
    """GLSL light name → its id (entries sharing a GLSL function share the id)."""
    names: dict[str, int] = {}
    for kind in LIGHT_KINDS.values():
        if kind.glsl:
            names.setdefault(kind.glsl, len(names))
    return names


def glsl_id(light: LightData) -> int:
    return glsl_kinds()[kind_of(light).glsl]


def glsl_light_ids() -> dict[str, int]:
    return {f"LIGHT_{name.upper()}": i for name, i in glsl_kinds().items()}


def light_types_glsl() -> str:
    """``generated/light_types.glsl``: every kind's include and the dispatchers the light
    loop, the capture and the accumulation call with a (usually constant) type."""
    kinds = {k.glsl: k for k in LIGHT_KINDS.values() if k.glsl}
    lines = [f'#include "{k.include}"' for k in kinds.values()]
    lines.append("LightSample light_sample_of_type(int i, int type, vec3 x) {")
    for name in kinds:
        lines.append(f"    if (type == LIGHT_{name.upper()}) return light_sample_{name}(i, x);")
    lines += [f"    return light_sample_{next(iter(kinds))}(i, x);", "}",
              "bool light_is_directional(int type) {",
              "    return " + " || ".join(f"type == LIGHT_{n.upper()}" for n, k in kinds.items()
                                         if k.directional) + ";", "}"]
    return "\n".join(lines) + "\n"
