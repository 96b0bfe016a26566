"""A dome as directional lights (delegate/lighting/dome_samples.py, layout.sample_lights):
the median cut keeps the dome's power and solid angle, splits it evenly, and finds a sky's
sun; the sample lights carry it, shadowed as the dome is, in the layout's last slots."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.lighting.dome_samples import cone_tan, median_cut, merge, uniform_leaves
from delegate.lighting.layout import layout_lights, sample_lights
from delegate.shading.dome import latlong_direction
from delegate.snapshot import LightData, LightType


def test_a_uniform_dome_splits_into_equal_cells_of_all_its_power():
    leaves = uniform_leaves((2.0, 1.0, 0.5))
    assert len(leaves) == 32
    np.testing.assert_allclose(leaves[:, 3:6].sum(axis=0), np.array([2.0, 1.0, 0.5]) * 4 * np.pi,
                               rtol=1e-9)
    assert leaves[:, 6].sum() == pytest.approx(4 * np.pi, rel=1e-9)
    share = leaves[:, 3] / leaves[:, 3].mean()
    assert share.min() > 0.9 and share.max() < 1.15
    np.testing.assert_allclose(np.linalg.norm(leaves[:, :3], axis=1), 1.0, atol=1e-12)
    for count in (1, 2, 8, 32):
        m = merge(leaves, count)
        assert len(m) == count
        np.testing.assert_allclose(m[:, 3:].sum(axis=0), leaves[:, 3:].sum(axis=0), rtol=1e-12)


def test_the_brightest_cell_holds_the_sun():
    h, w = 64, 128
    sky = np.full((h, w, 3), 0.1)
    sky[10:14, 40:44] = 500.0                       # a small bright patch
    sun = latlong_direction((42.0 / w), (12.0 / h))
    leaves = merge(median_cut(sky), 8)
    brightest = leaves[np.argmax(leaves[:, 3])]
    assert float(brightest[:3] @ sun) > 0.99
    # cells of equal power: the sun, ~94% of the sky's, is cut among the lights around it
    near = leaves[:, :3] @ sun > np.cos(np.radians(6.0))
    assert leaves[near, 3].sum() > 0.85 * leaves[:, 3].sum()


def test_a_cells_cone_is_as_wide_as_its_solid_angle():
    assert cone_tan(2 * np.pi) > 100.0              # a hemisphere: 90°
    assert cone_tan(2 * np.pi * (1 - np.cos(np.radians(30)))) == pytest.approx(
        np.tan(np.radians(30)), rel=1e-6)


def test_sample_lights_carry_the_dome_and_take_the_last_slots():
    dome = LightData("/dome", LightType.DOME, np.eye(4), (1, 1, 1), (1.0, 1.0, 1.0),
                     samples=tuple(map(tuple, uniform_leaves((1.0, 1.0, 1.0)))), diffuse=0.5)
    key = LightData("/key", LightType.DISTANT, np.eye(4), (1, 1, 1), (1, 1, 1),
                    irradiance=(3.0, 3.0, 3.0))
    samples = sample_lights(dome, 8)
    e = np.array([s.irradiance for s in samples])
    np.testing.assert_allclose(e.sum(axis=0), 0.5 * 4 * np.pi, rtol=1e-9)   # × diffuse
    for s, row in zip(samples, merge(np.asarray(dome.samples), 8)):
        np.testing.assert_allclose(s.to_light, row[:3], atol=1e-12)
        assert s.light_type == LightType.DOME_SAMPLE and s.specular == 0.0
    layout = layout_lights([dome, key], (np.full(3, -1.0), np.ones(3)), 512, dome_samples=8)
    assert layout.lights[0].prim_path == "/key"
    assert layout.dome_sample_count == 8 and layout.light_defines()["LIGHT_COUNT"] == 1
    assert layout.loop_uniforms() == {"u_dome_first": 1, "u_dome_count": 8}
    sizes = {layout.lights[light].light_type: layout.tile_sizes[t]
             for t, (light, _) in enumerate(layout.tiles)}
    assert sizes[LightType.DISTANT] == 512 and sizes[LightType.DOME_SAMPLE] == 128


def test_a_dome_gives_way_to_the_stages_own_lights():
    """16 samples asked for beside 3 lights: the dome halves its cut until all fit."""
    from delegate.lighting.dome_samples import uniform_leaves
    from delegate.lighting.layout import MAX_LIGHTS, layout_lights
    from delegate.snapshot import LightData, LightType
    dome = LightData("/dome", LightType.DOME, np.eye(4), (1, 1, 1), (1, 1, 1),
                     samples=tuple(tuple(r) for r in uniform_leaves(np.ones(3))))
    suns = [LightData(f"/sun{k}", LightType.DISTANT, np.eye(4), (1, 1, 1), (1, 1, 1),
                      irradiance=(1.0, 1.0, 1.0)) for k in range(3)]
    layout = layout_lights([dome, *suns], (np.full(3, -1.0), np.full(3, 1.0)), 64,
                           dome_samples=MAX_LIGHTS)
    kinds = [light.light_type for light in layout.lights]
    assert kinds.count(LightType.DISTANT) == 3
    assert kinds.count(LightType.DOME_SAMPLE) == MAX_LIGHTS // 2
