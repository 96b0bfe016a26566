"""passes/thickness_peel.py: the peeled thickness leaves the air gap out of d.

Two 0.2-unit plates, 0.4 apart, back-lit along the view axis: the camera sees the near
plate's exit face, the last exit on each light ray, so d is 0.8 from the nearest entry
and 0.4 (the matter only) when peeled; a single plate is unchanged."""

import numpy as np
import pytest
import trimesh

from delegate.bench import scenes as S

PLATE = 0.2      # world units, thickness of each plate
GAP = 0.4        # world units of air between them


def plates_snapshot(count: int):
    boxes = []
    for k in range(count):
        box = trimesh.creation.box([1.6, 1.6, PLATE])
        box.apply_translation([0, 0, 0.2 - k * (PLATE + GAP)])
        boxes.append(box)
    mesh = S.triangle_mesh("/World/plates", trimesh.util.concatenate(boxes), smooth=False)
    scene = S.SuiteScene("plates", mesh, S.camera(), 2.0)
    light = S.light_towards(180.0)
    return S.suite_snapshot(scene, light, S.translucent_material("marble")), scene.camera


@pytest.mark.gl
@pytest.mark.parametrize("count, nearest, peeled", [(2, 2 * PLATE + GAP, 2 * PLATE),
                                                    (1, PLATE, PLATE)])
def test_peeled_thickness_skips_the_air_gap(renderer_factory, count, nearest, peeled):
    snap, cam = plates_snapshot(count)
    d = {}
    for on in (False, True):
        f = renderer_factory(width=32, pixel_samples=1, peeled_thickness=on).render(
            snap, cam, aovs=("thickness",))
        centre = f["thickness"][12:20, 12:20, 0]
        assert np.all(np.isfinite(centre))
        d[on] = float(np.median(centre))
    # the shadow bias (~2 texels) is subtracted from both
    assert d[False] == pytest.approx(nearest, abs=0.02)
    assert d[True] == pytest.approx(peeled, abs=0.02)
