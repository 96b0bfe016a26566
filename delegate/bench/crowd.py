"""A scene of many small separate translucent prims (the plan bench's grapes): ``count``
spheres on a jittered grid, each its own Mesh prim (not instances), one material, one
distant light, a camera framing the bunch. Built as a SceneSnapshot (no USD, no GL)."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from ..geometry.camera_math import look_at
from ..snapshot import CameraData, Projection, SceneSnapshot
from .scenes import MATERIAL_PATH, light_towards, translucent_material, triangle_mesh

GRAPE_RADIUS_MM = 9.0
MM_PER_UNIT = 10.0                 # centimetres


def crowd_snapshot(count: int = 400, preset: str = "apple", subdivisions: int = 2,
                   light_angle: float = 150.0, seed: int = 0) -> tuple[SceneSnapshot, CameraData]:
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(count)))
    r = GRAPE_RADIUS_MM / MM_PER_UNIT
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=r)
    meshes = []
    for k in range(count):
        i, j = divmod(k, side)
        m = np.eye(4)
        m[:3, 3] = ((j - (side - 1) / 2) * 2.2 * r + rng.uniform(-0.1, 0.1) * r,
                    (i - (side - 1) / 2) * 2.2 * r + rng.uniform(-0.1, 0.1) * r,
                    rng.uniform(-0.5, 0.5) * r)
        mesh = triangle_mesh(f"/World/grape_{k:03d}", sphere)
        meshes.append(dataclasses.replace(mesh, world_from_object=m))
    half = side * 1.1 * r * 1.05
    distance = 8.0 * half
    cam = CameraData("/World/main_cam", look_at([0, 0, distance], [0, 0, 0], [0, 1, 0]),
                     Projection.PERSPECTIVE, focal_length=50.0,
                     horizontal_aperture=2 * 50.0 * half / distance,
                     vertical_aperture=2 * 50.0 * half / distance,
                     near=distance / 100, far=distance * 10)
    material = translucent_material(preset, ior=1.0)
    material = dataclasses.replace(material, translucent=dataclasses.replace(
        material.translucent, mm_per_unit=MM_PER_UNIT))
    snap = SceneSnapshot("<crowd>", 0.0, MM_PER_UNIT / 1000.0, "Y", tuple(meshes),
                         (light_towards(light_angle, 20.0),), {MATERIAL_PATH: material},
                         {cam.prim_path: cam})
    return snap, cam
