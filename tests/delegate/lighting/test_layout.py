"""The light layout's atlas (delegate/lighting/layout.py): tiles of several sizes packed
without overlap, and a finer focus tile only where it pays."""

from __future__ import annotations

import numpy as np

from delegate.geometry.camera_math import look_at
from delegate.lighting.layout import FOCUS_GAIN, layout_lights
from delegate.snapshot import LightData, LightType


def _distant(to_light, path="/d"):
    m = look_at(np.zeros(3), -np.asarray(to_light, float), [0, 1, 0])
    return LightData(path, LightType.DISTANT, m, (1, 1, 1), (1, 1, 1), irradiance=(1, 1, 1))


def _point(position, path="/p"):
    m = np.eye(4)
    m[:3, 3] = position
    return LightData(path, LightType.SPHERE, m, (1, 1, 1), (1, 1, 1), intensity=(1, 1, 1))


def test_tiles_of_several_sizes_pack_without_overlap():
    layout = layout_lights([_distant([0, 1, 0]), _point([0, 3, 0])],
                           (np.full(3, -1.0), np.ones(3)), 256)
    layout.tile_sizes[0] = 64                      # a smaller tile among the cube faces
    layout.pack()
    w, h = layout.atlas_size
    cover = np.zeros((h, w), int)
    for x, y, s in layout.rects:
        assert x + s <= w and y + s <= h
        cover[y:y + s, x:x + s] += 1
    assert cover.max() == 1
    assert cover.sum() == sum(s * s for s in layout.tile_sizes)


def test_a_focus_tile_only_where_its_texels_are_finer():
    floor = (np.array([-20.0, -1.0, -20.0]), np.array([20.0, 0.0, 20.0]))
    near = layout_lights([_distant([0.3, 1.0, 0.2])], floor, 512,
                         focus=(np.array([0.0, 0.5, 0.0]), 0.5))
    assert near.focus_tile[0] >= 0
    assert near.focus_texel[0] * FOCUS_GAIN <= near.texel_world[0]
    _, _, s = near.rects[near.focus_tile[0]]
    assert s == 512
    whole = layout_lights([_distant([0.3, 1.0, 0.2])], floor, 512,
                          focus=(np.array([0.0, -0.5, 0.0]), 18.0))
    assert whole.focus_tile == [-1]                 # the focus is the scene: no gain
