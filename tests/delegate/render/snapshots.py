"""Hand-built snapshots for renderer tests (no USD involved)."""

import numpy as np
import trimesh

from delegate.geometry.camera_math import look_at
from delegate.snapshot import (
    CameraData,
    LightData,
    LightType,
    MaterialData,
    MeshData,
    PreviewSurfaceData,
    Projection,
    SceneSnapshot,
)


def mesh(path, vertices, normals, faces, color=(0.5, 0.5, 0.5), xform=None, material=None,
         double_sided=False):
    v = np.asarray(vertices, dtype=np.float64)
    return MeshData(path, v, normals, np.asarray(faces), np.tile(color, (len(v), 1)),
                    np.ones(len(v)), np.arange(len(faces)), np.eye(4) if xform is None else xform,
                    material_path=material, double_sided=double_sided)


def sphere(path="/World/sphere", radius=1.0, centre=(0, 0, 0), subdivisions=5, **kw):
    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    xf = np.eye(4)
    xf[:3, 3] = centre
    return mesh(path, s.vertices, s.vertex_normals, s.faces, xform=xf, **kw)


def quad(path, centre, half_size, normal_axis=2, **kw):
    """An axis-aligned square facing +axis."""
    a, b = [i for i in range(3) if i != normal_axis]
    v = np.zeros((4, 3))
    for k, (u, w) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        v[k, a], v[k, b] = u * half_size, w * half_size
    v += np.asarray(centre, dtype=np.float64)
    n = np.zeros((4, 3))
    n[:, normal_axis] = 1.0
    faces = [[0, 1, 2], [0, 2, 3]]
    if np.cross(v[1] - v[0], v[2] - v[0])[normal_axis] < 0:
        faces = [[0, 2, 1], [0, 3, 2]]
    return mesh(path, v, n, faces, double_sided=True, **kw)


def perspective_camera(eye, target, focal=5.0, aperture=(2.0, 2.0), offsets=(0.0, 0.0),
                       up=(0, 1, 0)):
    return CameraData("/cam", look_at(eye, target, up), Projection.PERSPECTIVE, focal,
                      aperture[0], aperture[1], offsets[0], offsets[1], near=0.1, far=100.0)


def ortho_camera(eye, target, aperture=(3.0, 3.0), offsets=(0.0, 0.0), up=(0, 1, 0)):
    return CameraData("/cam", look_at(eye, target, up), Projection.ORTHOGRAPHIC, 5.0,
                      aperture[0], aperture[1], offsets[0], offsets[1], near=0.1, far=100.0)


def distant_light(to_light, irradiance, path="/light", shadow=True):
    to_light = np.asarray(to_light, dtype=np.float64)
    m = look_at([0, 0, 0], -to_light, [0, 1, 0])  # light looks down -Z = along -to_light
    return LightData(path, LightType.DISTANT, m, (1, 1, 1), (0, 0, 0),
                     irradiance=(irradiance,) * 3, shadow=shadow)


def point_light(position, intensity, path="/point", shadow=True):
    m = np.eye(4)
    m[:3, 3] = position
    return LightData(path, LightType.SPHERE, m, (1, 1, 1), (0, 0, 0),
                     intensity=(intensity,) * 3, shadow=shadow)


def lambert(path="/Looks/lambert", albedo=0.5):
    return MaterialData(path, PreviewSurfaceData(diffuse_color=(albedo,) * 3,
                                                 specular_color=(0, 0, 0),
                                                 use_specular_workflow=True))


def snapshot(meshes, lights, materials=()):
    return SceneSnapshot("<test>", 0.0, 0.01, "Y", tuple(meshes), tuple(lights),
                         {m.prim_path: m for m in materials}, {})
