"""passes/accumulate.py: where the accumulation cube is captured from (accumulationPoint).

Two boxes of edge 1 and 2 whose centres are 3 apart: the bounding-box centre and the
area-weighted surface centroid differ and are known in closed form; the suite torus's
centroid lies in its hole, and ``centroid_inside`` moves it into the tube."""

import numpy as np
import pytest
import trimesh

from delegate.bench import scenes as S
from delegate.errors import SettingsError
from delegate.passes.accumulate import (
    accumulation_point,
    ray_hits,
    surface_centroid,
    world_triangles,
)
from delegate.settings import ACCUMULATION_POINTS, RenderSettings


def two_boxes(offset=(0.0, 0.0, 0.0)):
    small = trimesh.creation.box([1.0, 1.0, 1.0])
    big = trimesh.creation.box([2.0, 2.0, 2.0])
    big.apply_translation([3.0, 0.0, 0.0])
    mesh = S.triangle_mesh("/World/boxes", trimesh.util.concatenate([small, big]), smooth=False)
    m = np.eye(4)
    m[:3, 3] = offset
    import dataclasses
    return dataclasses.replace(mesh, world_from_object=m)


def test_centroid_of_two_boxes_is_area_weighted():
    mesh = two_boxes(offset=(0.0, 1.0, 0.0))
    # areas 6 and 24 at x = 0 and 3: x̄ = 72/30 = 2.4; bbox x ∈ [−0.5, 4] → centre 1.75
    assert np.allclose(accumulation_point(mesh, "centroid"), [2.4, 1.0, 0.0], atol=1e-6)
    assert np.allclose(accumulation_point(mesh, "bbox_centre"), [1.75, 1.0, 0.0], atol=1e-6)
    # the centroid lies inside the big box: centroid_inside keeps it
    assert np.allclose(accumulation_point(mesh, "centroid_inside", [S.light_towards(0.0)]),
                       [2.4, 1.0, 0.0], atol=1e-6)


def test_centroid_uses_every_instance():
    import dataclasses
    mesh = two_boxes()
    shift = np.eye(4)
    shift[:3, 3] = [0.0, 0.0, 10.0]
    inst = dataclasses.replace(mesh, instance_transforms=np.stack([np.eye(4), shift]))
    assert np.allclose(surface_centroid(world_triangles(inst)), [2.4, 0.0, 5.0], atol=1e-6)


def test_torus_centroid_inside_moves_into_the_tube_towards_the_light():
    scene = S.build_scene("torus")            # major radius 0.8, minor 0.35, axis +Y
    light = S.suite_light("torus", "back")
    assert np.allclose(accumulation_point(scene.mesh, "centroid"), 0.0, atol=1e-6)
    p = accumulation_point(scene.mesh, "centroid_inside", [light])
    ring = np.hypot(p[0], p[2])
    assert np.hypot(ring - 0.8, p[1]) < 0.35                       # inside the tube
    assert p @ light.to_light > 0                                  # on the light's side
    t = ray_hits(world_triangles(scene.mesh), p, np.array([0.0, 1.0, 0.0]))
    assert len(t) % 2 == 1                                         # parity: inside


def test_lit_centroid_moves_towards_the_light_and_falls_back_when_unlit():
    scene = S.build_scene("sphere")
    p = accumulation_point(scene.mesh, "lit_centroid", [S.light_towards(0.0)])
    assert p[2] > 0.5 and abs(p[0]) < 1e-3 and abs(p[1]) < 1e-3  # cos-weighted cap: 2/3
    assert np.allclose(accumulation_point(scene.mesh, "lit_centroid", []), 0.0, atol=1e-3)


def test_validate_rejects_an_unknown_accumulation_point():
    assert RenderSettings().accumulation_point in ACCUMULATION_POINTS
    with pytest.raises(SettingsError, match="accumulationPoint"):
        RenderSettings(accumulation_point="nowhere").validate()
    s = RenderSettings().with_overrides({"accumulationPoint": "centroid_inside"})
    assert s.accumulation_point == "centroid_inside"


@pytest.mark.gl
def test_every_accumulation_point_renders_a_finite_torus(renderer_factory):
    scene = S.build_scene("torus")
    light = S.suite_light("torus", "back")
    snap = S.suite_snapshot(scene, light, S.translucent_material("skin1"))
    means = {}
    for mode in ACCUMULATION_POINTS:
        f = renderer_factory(width=32, pixel_samples=1, shadow_map_size=256,
                             cube_face_size=16, accumulation_point=mode,
                             translucency_model="banterle").render(
            snap, scene.camera, aovs=("color", "translucency"))
        t = f["translucency"][f["color"][..., 3] > 0.99]
        assert np.isfinite(t).all() and (t >= 0).all()
        means[mode] = float(t.mean())
    # from inside the tube the cube sees matter in every direction: a brighter glow
    assert means["centroid_inside"] > 1.5 * means["bbox_centre"]
