"""SceneSnapshot + camera → a Mitsuba 3 scene description (pure data; Mitsuba not imported).

A :class:`MitsubaScene` is the JSON-able ``mi.load_dict`` tree (meshes as PLY
placeholders and environment images as ``"<image:NAME>"`` that ``render.py`` resolves)
plus the world-space mesh arrays and images; its :meth:`~MitsubaScene.digest` is the
reference cache key, so equal scenes share a reference. Lights: ``lighting/mitsuba.py``. The
matching rules (camera, lights, materials, boundaries): docs/accuracy.md."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ExportError
from ..geometry.camera_math import conformed_window, image_size
from ..lighting.export import export_light
from ..lighting.mitsuba import IMAGE_PLACEHOLDER, SUN_PLACEHOLDER
from ..shading.materials import BOUNDARIES, export_material
from ..snapshot import CameraData, Projection, SceneSnapshot

__all__ = [
    "BOUNDARIES",
    "IMAGE_PLACEHOLDER",
    "MESH_PLACEHOLDER",
    "SUN_PLACEHOLDER",
    "ExportError",
    "ExportOptions",
    "MitsubaScene",
    "export_scene",
    "sun_envmap",
    "write_ply",
]

MESH_PLACEHOLDER = "<mesh:{}>"
SUN_MAP_HEIGHT = 1024            # envmap rows (0.18° texels: a 5° disk spans ~28)


@dataclass(frozen=True)
class ExportOptions:
    boundary: str = "null"           # null | dielectric | roughdielectric
    max_depth: int = 1024            # path length cap (high-albedo media need long paths)
    rr_depth: int = 1024             # Russian roulette start (late: keep the estimate unbiased)
    integrator: str = "volpathmis"   # far lower variance than volpath for chromatic media
    export_specular: bool = False    # preview-surface GGX lobe: no Mitsuba BSDF matches
                                     # UsdPreviewSurface's sum of lobes, so True is refused
    sun_angle: float = 0.0           # degrees: distant lights become a sun disk of this
                                     # angular diameter in an envmap (0: delta directional).
                                     # A rough boundary needs it: light leaving the medium
                                     # meets a delta light only through next-event
                                     # estimation at the peaked GGX lobe (fireflies); a disk
                                     # lets BSDF sampling hit it too, weighted by MIS


@dataclass(eq=False)
class MitsubaScene:
    description: dict
    meshes: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    width: int = 0
    height: int = 0
    images: dict[str, np.ndarray] = field(default_factory=dict)   # (H, W, 3) float32

    def digest(self) -> str:
        """sha256 of the description, every mesh's and every image's bytes (the reference
        cache key)."""
        h = hashlib.sha256(json.dumps(self.description, sort_keys=True).encode())
        for name in sorted(self.meshes):
            h.update(name.encode())
            for arr in self.meshes[name]:
                h.update(np.ascontiguousarray(arr).tobytes())
        for name in sorted(self.images):
            h.update(name.encode())
            h.update(np.ascontiguousarray(self.images[name], np.float32).tobytes())
        return h.hexdigest()


def export_scene(snapshot: SceneSnapshot, camera: CameraData, width: int,
                 height: int | None = None, options: ExportOptions | None = None) -> MitsubaScene:
    """The whole frame: sensor, emitters and one shape per (mesh, instance)."""
    options = options or ExportOptions()
    if options.boundary not in BOUNDARIES:
        raise ExportError(f"reference boundary {options.boundary!r} not one of {BOUNDARIES}")
    if options.export_specular:
        raise ExportError("export_specular: UsdPreviewSurface's specular lobe has no matching "
                          "Mitsuba BSDF")
    width, height = image_size(camera, width, height)
    desc = {"type": "scene",
            "integrator": {"type": options.integrator, "max_depth": options.max_depth,
                           "rr_depth": options.rr_depth},
            "sensor": export_camera(camera, width, height)}
    images: dict[str, np.ndarray] = {}
    for i, light in enumerate(snapshot.lights):
        desc[f"emitter_{i}"] = export_light(light, options.sun_angle, images)
    scene = MitsubaScene(desc, width=width, height=height, images=images)
    for mesh in snapshot.meshes:
        if not mesh.visible:
            continue
        material = snapshot.material_of(mesh)
        mats = [mesh.world_from_object] if mesh.instance_transforms is None else \
            [mesh.world_from_object @ m for m in mesh.instance_transforms]
        for k, world_from_object in enumerate(mats):
            name = f"{_safe(mesh.prim_path)}_{k}"
            scene.meshes[name] = _world_mesh(mesh, world_from_object)
            desc[f"shape_{name}"] = {"type": "ply", "filename": MESH_PLACEHOLDER.format(name),
                                     "face_normals": False,
                                     **export_material(material, options.boundary, mesh.prim_path)}
    return scene


def export_camera(camera: CameraData, width: int, height: int) -> dict:
    if camera.projection != Projection.PERSPECTIVE:
        raise ExportError(f"<{camera.prim_path}>: only perspective cameras are exported")
    left, right, bottom, top = conformed_window(camera, width / height)
    if abs(left + right) > 1e-9 or abs(bottom + top) > 1e-9:
        raise ExportError(f"<{camera.prim_path}>: aperture offsets are not exported")
    m = camera.world_from_camera
    eye = m[:3, 3]
    forward = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    return {"type": "perspective", "fov_axis": "x",
            "fov": math.degrees(2.0 * math.atan(right)),
            "near_clip": float(camera.near), "far_clip": float(camera.far),
            "to_world": {"look_at": {"origin": _vec(eye), "target": _vec(eye + forward),
                                     "up": _vec(m[:3, 1])}},
            "film": {"type": "hdrfilm", "width": int(width), "height": int(height),
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"}}


def sun_envmap(to_light, angle_deg: float, irradiance, height: int = SUN_MAP_HEIGHT) -> np.ndarray:
    """A (height, 2·height, 3) lat-long map in Mitsuba's envmap convention (u = atan2(x, −z)
    /2π, v = acos(y)/π of the direction towards the emitter) that is black but for a disk of
    ``angle_deg`` diameter around ``to_light``, of uniform radiance scaled so that a surface
    facing it receives exactly ``irradiance`` from the texels as sampled (Σ L cos Δω)."""
    w = 2 * height
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(w) + 0.5) / w
    theta, phi = np.pi * v[:, None], 2.0 * np.pi * u[None, :]
    d = np.stack(np.broadcast_arrays(np.sin(theta) * np.sin(phi), np.cos(theta),
                                     -np.sin(theta) * np.cos(phi)), axis=-1)
    axis = np.asarray(to_light, float) / np.linalg.norm(to_light)
    cos = d @ axis
    inside = cos >= np.cos(np.radians(angle_deg) / 2.0)
    solid = (2.0 * np.pi / w) * (np.pi / height) * np.sin(theta) * np.ones_like(phi)
    received = float((cos * solid)[inside].sum())
    if not inside.any() or received <= 0.0:
        raise ExportError(f"a sun of {angle_deg}° is below the envmap's resolution")
    image = np.zeros((height, w, 3), np.float32)
    image[inside] = np.asarray(irradiance, float) / received
    return image


def _world_mesh(mesh, world_from_object):
    pts = np.c_[mesh.points.astype(np.float64), np.ones(len(mesh.points))] @ world_from_object.T
    normal_from_object = np.linalg.inv(world_from_object[:3, :3]).T
    n = mesh.normals.astype(np.float64) @ normal_from_object.T
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    idx = mesh.indices.astype(np.uint32)
    if np.linalg.det(world_from_object[:3, :3]) < 0:
        idx = idx[:, ::-1]
    return (np.ascontiguousarray(pts[:, :3], np.float32), np.ascontiguousarray(n, np.float32),
            np.ascontiguousarray(idx))


def write_ply(path, points: np.ndarray, normals: np.ndarray, indices: np.ndarray):
    """Binary little-endian PLY with per-vertex normals (what Mitsuba's ``ply`` reads)."""
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"element vertex {len(points)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              f"element face {len(indices)}\nproperty list uchar uint vertex_indices\n"
              "end_header\n").encode()
    verts = np.hstack([points, normals]).astype("<f4")
    faces = np.zeros(len(indices), dtype=[("n", "u1"), ("i", "<u4", 3)])
    faces["n"] = 3
    faces["i"] = indices
    with open(path, "wb") as f:
        f.write(header)
        f.write(verts.tobytes())
        f.write(faces.tobytes())


def _vec(v) -> list[float]:
    return [float(x) for x in v]


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}


def _safe(prim_path: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in prim_path).strip("_") or "mesh"
