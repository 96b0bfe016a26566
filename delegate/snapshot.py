"""Frozen scene data: what the USD readers produce and the GPU prims consume.

No pxr and no GL objects live here (pbrt's scene entities). Every entity carries the
``prim_path`` it came from. Matrices are 4x4 float64 numpy arrays in the *column-vector*
convention (``p_world = world_from_object @ p_object``), i.e. the transpose of USD's
row-vector ``Gf.Matrix4d``. Colours are linear RGB. Lengths are scene units unless a
name says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property

import numpy as np


def _frozen(a, dtype) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MaterialSubset:
    """A ``materialBind`` face GeomSubset of a mesh: its authored face indices and the
    material bound to it (usd/geom_subsets.py splits the mesh into one draw per subset)."""

    prim_path: str
    material_path: str | None
    faces: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class MeshData:
    """A triangulated, drawable mesh in object space.

    ``points`` (V,3), ``normals`` (V,3) and ``colors`` (V,3) are per *drawn vertex*
    (face-varying data is already split); ``indices`` (T,3) index them with
    counter-clockwise front faces (leftHanded meshes are already flipped).
    ``face_ids`` (T,) gives the authored USD face each triangle came from.
    """

    prim_path: str
    points: np.ndarray
    normals: np.ndarray
    indices: np.ndarray
    colors: np.ndarray
    opacity: np.ndarray
    face_ids: np.ndarray
    world_from_object: np.ndarray
    material_path: str | None = None
    double_sided: bool = False
    visible: bool = True
    purpose: str = "default"
    uvs: np.ndarray | None = None
    instance_transforms: np.ndarray | None = None  # (I,4,4) world_from_instance, None = one
    material_subsets: tuple[MaterialSubset, ...] = ()  # drawn as separate MeshData
    instance_colors: np.ndarray | None = None      # (I,3) per-instance displayColor, None = vertex
    instance_materials: tuple[str | None, ...] | None = None  # per instance, None = material_path

    def __post_init__(self):
        for name, dtype in (("points", np.float32), ("normals", np.float32),
                            ("indices", np.uint32), ("colors", np.float32),
                            ("opacity", np.float32), ("face_ids", np.int32),
                            ("world_from_object", np.float64)):
            object.__setattr__(self, name, _frozen(getattr(self, name), dtype))
        if self.uvs is not None:
            object.__setattr__(self, "uvs", _frozen(self.uvs, np.float32))
        if self.instance_transforms is not None:
            object.__setattr__(self, "instance_transforms",
                               _frozen(self.instance_transforms, np.float64))
        if self.instance_colors is not None:
            object.__setattr__(self, "instance_colors", _frozen(self.instance_colors, np.float32))

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0]) * self.instance_count

    @property
    def instance_count(self) -> int:
        return 1 if self.instance_transforms is None else int(self.instance_transforms.shape[0])

    @cached_property
    def object_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self.points) == 0:
            return np.zeros(3), np.zeros(3)
        return self.points.min(axis=0).astype(np.float64), self.points.max(axis=0).astype(np.float64)

    @cached_property
    def _world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.object_bounds
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        mats = [self.world_from_object] if self.instance_transforms is None else \
            [self.world_from_object @ m for m in self.instance_transforms]
        w = np.concatenate([(corners @ m.T)[:, :3] for m in mats])
        return w.min(axis=0), w.max(axis=0)

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World AABB (lo, hi) of the transformed object-space box of every instance:
        conservative (a rotated box grows), computed once per MeshData."""
        return self._world_bounds


class Projection(str, Enum):
    PERSPECTIVE = "perspective"
    ORTHOGRAPHIC = "orthographic"


@dataclass(frozen=True, eq=False)
class CameraData:
    """A USD camera. Apertures and focal length are in scene units (USD's tenths of a
    scene unit already divided by 10); the camera looks down its local -Z."""

    prim_path: str
    world_from_camera: np.ndarray
    projection: Projection
    focal_length: float
    horizontal_aperture: float
    vertical_aperture: float
    horizontal_aperture_offset: float = 0.0
    vertical_aperture_offset: float = 0.0
    near: float = 1.0
    far: float = 1.0e6

    def __post_init__(self):
        object.__setattr__(self, "world_from_camera", _frozen(self.world_from_camera, np.float64))

    @property
    def aspect(self) -> float:
        return self.horizontal_aperture / self.vertical_aperture


class LightType(str, Enum):
    DISTANT = "distant"
    SPHERE = "sphere"      # radius 0 / treatAsPoint: a point light
    RECT = "rect"
    DISK = "disk"
    DOME = "dome"
    CAMERA = "camera"      # the default headlight (a distant light along the view)
    DOME_SAMPLE = "dome_sample"  # one cell of a dome's median cut (a directional light)


@dataclass(frozen=True, eq=False)
class LightData:
    """A UsdLux light reduced to what the rasterizer evaluates (``usd/light.py`` reads it).
    ``radiance`` = intensity·2^exposure·color, already divided by the area when
    ``normalize`` is on; the comments say which light types use a field.
    Units per light type: docs/model.md § delegate/usd/light.py.
    """

    prim_path: str
    light_type: LightType
    world_from_light: np.ndarray  # distant: to_light = its +Z; rect and disk emit along −Z
    color: tuple[float, float, float]
    radiance: tuple[float, float, float]  # dome: the mean radiance over the sphere
    # distant: RGB W/m² on a surface facing the light
    irradiance: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # sphere / rect / disk: RGB W/sr of the point approximation at ``position`` (rect and
    # disk with a cosine lobe)
    intensity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    width: float = 0.0
    height: float = 0.0
    angle: float = 0.53
    cone_angle: float = 180.0      # ShapingAPI: degrees, half-angle
    cone_softness: float = 0.0     # ShapingAPI
    shadow: bool = True
    cone_tan: float = 0.0  # dome sample: tan of its cell's half-angle (its shadow's softness)
    diffuse: float = 1.0
    specular: float = 1.0
    # dome: its 9 RGB SH coefficients in world space (``shading/sh.py`` order); empty:
    # a uniform ``radiance``
    sh_radiance: tuple = ()
    texture_file: str = ""  # dome: the resolved lat-long image ("" for a colour dome)
    # dome: texels × this (intensity·2^exposure·color) are the radiance
    texture_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    # dome: the median cut of its radiance (lighting/dome_samples.py), leaves of
    # (dx, dy, dz, Er, Eg, Eb, Ω) in world space
    samples: tuple = ()
    # the authored inputs:normalize (the radiance was divided by the authored area; the
    # reference exporter redoes it with the world-space area)
    normalize: bool = False

    def __post_init__(self):
        object.__setattr__(self, "world_from_light", _frozen(self.world_from_light, np.float64))

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.world_from_light[:3, 3])

    @property
    def to_light(self) -> np.ndarray:
        """Unit world direction towards a distant light (its +Z axis)."""
        z = np.asarray(self.world_from_light[:3, 2], dtype=np.float64)
        return z / np.linalg.norm(z)

    @property
    def is_spot(self) -> bool:
        return self.cone_angle < 90.0


# UsdUVTexture output → channel index; RGB_CHANNELS (-1) = outputs:rgb
RGB_CHANNELS = -1
TEXTURE_CHANNELS = {"rgb": RGB_CHANNELS, "r": 0, "g": 1, "b": 2, "a": 3}


@dataclass(frozen=True)
class TextureData:
    """One ``UsdUVTexture`` node feeding one surface input (GL-free: a path + params;
    the GPU side decodes and caches pixels by ``file``).

    ``file``: resolved path (package paths ``a.usdz[tex.png]`` allowed). ``wrap_s/t``:
    repeat | clamp | mirror | black. ``color_space``: sRGB | raw | auto (auto = sRGB for
    8-bit 3/4-channel images). value = texel·scale + bias; ``fallback`` when unreadable.
    ``channel``: the output used (``TEXTURE_CHANNELS``). ``uv_primvar``: the primvar
    the reader names (the mesh's uvs come from it, else from ``st``). ``uv_transform``:
    UsdTransform2d as (scale_x, scale_y, rotation degrees, translation_x, translation_y),
    applied ``scale → rotate → translate``.
    """

    file: str
    wrap_s: str = "repeat"
    wrap_t: str = "repeat"
    scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bias: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    fallback: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    color_space: str = "auto"
    channel: int = RGB_CHANNELS
    uv_primvar: str = "st"
    uv_transform: tuple[float, float, float, float, float] = (1.0, 1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PreviewSurfaceData:
    """UsdPreviewSurface inputs the forward pass evaluates (linear RGB).

    ``textures``: (input name, TextureData) pairs for inputs driven by a UsdUVTexture
    (diffuseColor, emissiveColor, roughness, metallic, opacity, normal); the constant
    field keeps the value used where the texture is absent. ``opacity_threshold`` > 0:
    masked (fragments with opacity below it are discarded, the rest opaque)."""

    diffuse_color: tuple[float, float, float] = (0.18, 0.18, 0.18)
    emissive_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    specular_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    use_specular_workflow: bool = False
    metallic: float = 0.0
    roughness: float = 0.5
    opacity: float = 1.0
    ior: float = 1.5
    diffuse_from_display_color: bool = False
    opacity_threshold: float = 0.0
    textures: tuple[tuple[str, TextureData], ...] = ()

    def texture(self, input_name: str) -> TextureData | None:
        return dict(self.textures).get(input_name)

    @property
    def blended(self) -> bool:
        """Drawn with alpha blending (opacity < 1 or an opacity texture, not masked)."""
        return self.opacity_threshold <= 0.0 and (
            self.opacity < 1.0 or self.texture("opacity") is not None)


@dataclass(frozen=True)
class TranslucentData:
    """JadeTranslucent inputs. ``sigma_s``/``sigma_a`` are per millimetre as authored;
    ``mm_per_unit`` (from the stage's metersPerUnit) converts them to scene units."""

    sigma_s: tuple[float, float, float] = (2.19, 2.62, 3.00)
    sigma_a: tuple[float, float, float] = (0.0021, 0.0041, 0.0071)
    ior: float = 1.3
    diffuse_color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    mm_per_unit: float = 10.0
    # inputs:colorSource: "medium" = the surface colour is the medium's reflectance
    # (shading/medium.py); "diffuseColor" = diffuse_color as an opaque Lambert albedo
    color_source: str = "medium"

    @property
    def medium_surface(self) -> bool:
        return self.color_source != "diffuseColor"

    @property
    def sigma_s_scene(self) -> np.ndarray:
        return np.asarray(self.sigma_s, dtype=np.float64) * self.mm_per_unit

    @property
    def sigma_a_scene(self) -> np.ndarray:
        return np.asarray(self.sigma_a, dtype=np.float64) * self.mm_per_unit


@dataclass(frozen=True)
class MaterialData:
    """A bound material: a preview surface, optionally with the jade translucent node."""

    prim_path: str
    surface: PreviewSurfaceData = field(default_factory=PreviewSurfaceData)
    translucent: TranslucentData | None = None

    @property
    def is_translucent(self) -> bool:
        return self.translucent is not None


@dataclass(frozen=True, eq=False)
class SceneSnapshot:
    """Everything needed to draw one frame, at one time code."""

    stage_path: str
    time_code: float
    meters_per_unit: float
    up_axis: str
    meshes: tuple[MeshData, ...]
    lights: tuple[LightData, ...]
    materials: dict[str, MaterialData]
    cameras: dict[str, CameraData]
    warnings: tuple[str, ...] = ()

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        visible = [m for m in self.meshes if m.visible]
        if not visible:
            return np.zeros(3), np.zeros(3)
        bounds = [m.world_bounds() for m in visible]
        return (np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0))

    def material_of(self, mesh: MeshData) -> MaterialData | None:
        return self.materials.get(mesh.material_path) if mesh.material_path else None
