"""Small snapshots for the stability suite (32–48 px images: llvmpipe on 2 cores)."""

import dataclasses

import numpy as np
import trimesh

from delegate.bench import scenes as S
from delegate.geometry.camera_math import look_at
from delegate.snapshot import CameraData, LightData, LightType, Projection


def with_ior(material, ior):
    return dataclasses.replace(material, translucent=dataclasses.replace(material.translucent,
                                                                         ior=ior))


def with_sigma(material, sigma_s, sigma_a):
    t = dataclasses.replace(material.translucent, sigma_s=(sigma_s,) * 3, sigma_a=(sigma_a,) * 3)
    return dataclasses.replace(material, translucent=t)


def ortho_front(half=1.0):
    return CameraData("/cam", look_at([0, 0, 5], [0, 0, 0], [0, 1, 0]), Projection.ORTHOGRAPHIC,
                      5.0, 2 * half, 2 * half, near=0.1, far=100.0)


def slab(thickness, half=0.9):
    tm = trimesh.creation.box([2 * half, 2 * half, thickness])
    return S.SuiteScene("slab", S.triangle_mesh("/World/slab", tm, smooth=False),
                        ortho_front(1.2 * half), 2.0)


def point_light(position, intensity=3.0):
    m = np.eye(4)
    m[:3, 3] = position
    return LightData("/point", LightType.SPHERE, m, (1, 1, 1), (0, 0, 0),
                     intensity=(intensity,) * 3)


def object_mean(frame, aov="translucency"):
    cov = frame["color"][..., 3] > 0.99
    return frame[aov][cov].mean(axis=0)
