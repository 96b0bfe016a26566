"""The MaterialX subsurface look and its JadeTranslucent twin (delegate/bench/subsurface.py):
the standard_surface sphere read from USD renders equal to a JadeTranslucent sphere that
carries the σ the mapping computes. (The Mitsuba checks of the same looks are the bench's:
``hdjade bench subsurface``; figures in docs/accuracy.md.)"""

import numpy as np
import pytest

from delegate.bench.subsurface import LOOKS, look_material, twin_difference
from delegate.shading.subsurface import medium_from_albedo


@pytest.mark.parametrize("light", ["front", "back"])
def test_standard_surface_sphere_equals_its_jade_twin(renderer_factory, light):
    r = renderer_factory(width=32, height=32, pixel_samples=1, shadow_map_size=256,
                         cube_face_size=16)
    result = twin_difference(r, "skin", light)
    assert result["peak"] > 0.05                                 # a lit, visible sphere
    # σ rounded to float32 by the twin's color3f inputs: ≤ 1e-6 of the image
    assert result["max_abs_difference"] <= 1e-6


def test_look_sigma_is_the_mapping_per_millimetre():
    color, radius_mm, scale = LOOKS["skin"]
    m = look_material("skin", mm_per_unit=2.0)
    s, a = medium_from_albedo(color, np.asarray(radius_mm) * scale)   # per mm: radius in mm
    assert m.translucent.sigma_s == pytest.approx(tuple(s)) and m.translucent.sigma_a == \
        pytest.approx(tuple(a))
    twin = look_material("skin", mm_per_unit=2.0, twin=True)
    assert twin.surface == m.surface
    assert twin.translucent.sigma_s == pytest.approx(m.translucent.sigma_s, rel=1e-6)
