"""Light export (delegate/lighting/mitsuba.py), pure: every UsdLux light our
LightData describes against the Mitsuba dict it becomes — radiance, sizes, and transforms
applied to test points — and the dome texture's remap, texel by texel."""

import math

import numpy as np
import pytest
from pxr import UsdGeom

from delegate.bench import look_stage as L
from delegate.errors import ExportError
from delegate.lighting.export import export_light
from delegate.lighting.mitsuba import (
    dome_rotation,
    mitsuba_envmap,
    world_radiance,
    world_shape,
)
from delegate.reference.mitsuba_export import MitsubaScene, export_scene
from delegate.shading.dome import latlong_direction, latlong_uv
from delegate.snapshot import LightData, LightType

from .light_scenes import new_stage, plane_stage, read

POS = np.array([0.4, 1.3, -0.7])


def _aimed(scale=1.0):
    m = L.aim(POS, [0.1, 0.0, 0.2]) @ np.diag([scale, scale, scale, 1.0])
    return m


def _apply(node, point, w=1.0):
    m = np.asarray(node["matrix"])
    return (m @ np.r_[point, w])[:3]


def _light(kind, **kw):
    kw.setdefault("world_from_light", _aimed())
    return LightData(f"/World/{kind.value}", kind, color=(1, 1, 1), **kw)


def test_sphere_light_becomes_an_emitting_sphere_of_its_radiance():
    light = _light(LightType.SPHERE, radiance=(2.0, 1.0, 0.5), radius=0.25)
    em = export_light(light)
    assert em["type"] == "sphere" and em["emitter"]["type"] == "area"
    assert em["emitter"]["radiance"]["value"] == [2.0, 1.0, 0.5]
    np.testing.assert_allclose(_apply(em["to_world"], [0, 0, 0]), POS, atol=1e-12)
    np.testing.assert_allclose(_apply(em["to_world"], [1, 0, 0]), POS + [0.25, 0, 0], atol=1e-12)
    assert em["bsdf"]["reflectance"]["value"] == [0.0, 0.0, 0.0]       # reflects nothing


def test_scaled_normalized_sphere_follows_usdlux():
    """Authored r 0.1 under scale 3: the reader's (and the world's) sphere has r 0.3 and,
    normalized, L is the intensity over 4π·0.3²."""
    stage = new_stage()
    L.sphere_light(stage, "/World/ball", POS, 0.1, 10.0, scale=3.0)
    light = read(stage, 8)[0].lights[0]
    assert light.radius == pytest.approx(0.3) and light.normalize
    em = export_light(light)
    np.testing.assert_allclose(_apply(em["to_world"], [0, 1, 0]), POS + [0, 0.3, 0], atol=1e-6)
    L_spec = 10.0 / (4 * math.pi * 0.3 ** 2)
    np.testing.assert_allclose(em["emitter"]["radiance"]["value"], [L_spec] * 3, rtol=1e-6)
    shape = world_shape(light)
    assert shape.area == pytest.approx(4 * math.pi * 0.09, rel=1e-6)
    assert shape.authored_area == pytest.approx(4 * math.pi * 0.09, rel=1e-6)


def test_unnormalized_scaled_light_keeps_its_radiance():
    light = _light(LightType.DISK, radiance=(3.0, 3.0, 3.0), radius=0.2,
                   world_from_light=_aimed(2.0))
    shape = world_shape(light)      # the reader's sizes are the world's: the scale is in
    assert shape.area == pytest.approx(math.pi * 0.04)      # them, not applied again
    np.testing.assert_allclose(world_radiance(light, shape), 3.0)


def test_sphere_under_a_non_uniform_scale_is_refused():
    m = _aimed() @ np.diag([1.0, 2.0, 1.0, 1.0])
    light = _light(LightType.SPHERE, radiance=(1, 1, 1), radius=0.2, world_from_light=m)
    with pytest.raises(ExportError, match="/World/sphere"):
        export_light(light)


def test_rect_light_spans_width_by_height_and_emits_along_its_minus_z():
    m = _aimed(1.5)
    light = _light(LightType.RECT, radiance=(4.0, 4.0, 4.0), width=0.8, height=0.5,
                   world_from_light=m, normalize=True)
    em = export_light(light)
    assert em["type"] == "rectangle"
    corners = [_apply(em["to_world"], [x, y, 0]) for x in (-1, 1) for y in (-1, 1)]
    # the light's sizes are world sizes (the reader applied the transform's scale): the
    # corners lie at ±w/2, ±h/2 along its unit axes, the scale not applied again
    unit = m / np.r_[np.linalg.norm(m[:3, :3], axis=0), 1.0]
    expected = [(unit @ [x * 0.4, y * 0.25, 0, 1])[:3] for x in (-1, 1) for y in (-1, 1)]
    assert sorted(map(tuple, np.round(corners, 9))) == sorted(map(tuple, np.round(expected, 9)))
    normal = _apply(em["to_world"], [0, 0, 1], w=0.0)   # Mitsuba emits along +Z …
    np.testing.assert_allclose(normal / np.linalg.norm(normal),
                               -m[:3, 2] / np.linalg.norm(m[:3, 2]), atol=1e-12)  # … = −Z
    # the reader's radiance, already divided by the world area under normalize
    np.testing.assert_allclose(em["emitter"]["radiance"]["value"], [4.0] * 3)


def test_disk_light_radius_and_orientation():
    light = _light(LightType.DISK, radiance=(1.0, 2.0, 3.0), radius=0.3)
    em = export_light(light)
    m = light.world_from_light
    assert em["type"] == "disk"
    np.testing.assert_allclose(_apply(em["to_world"], [1, 0, 0]), (m @ [0.3, 0, 0, 1])[:3],
                               atol=1e-12)
    np.testing.assert_allclose(_apply(em["to_world"], [0, 1, 0]), (m @ [0, -0.3, 0, 1])[:3],
                               atol=1e-12)
    normal = _apply(em["to_world"], [0, 0, 1], w=0.0)
    np.testing.assert_allclose(normal, -m[:3, 2], atol=1e-12)
    assert em["emitter"]["radiance"]["value"] == [1.0, 2.0, 3.0]


def test_point_light_with_a_cone_becomes_a_hard_spot():
    light = _light(LightType.SPHERE, radiance=(5, 5, 5), intensity=(5.0, 4.0, 3.0),
                   cone_angle=20.0)
    em = export_light(light)
    assert em["type"] == "spot"
    assert em["cutoff_angle"] == em["beam_width"] == 20.0
    assert em["intensity"]["value"] == [5.0, 4.0, 3.0]
    la = em["to_world"]["look_at"]
    np.testing.assert_allclose(la["origin"], POS)
    axis = np.subtract(la["target"], la["origin"])
    m = light.world_from_light
    np.testing.assert_allclose(axis, -m[:3, 2] / np.linalg.norm(m[:3, 2]), atol=1e-12)


def test_wide_cone_is_exported_as_authored():
    light = _light(LightType.SPHERE, radiance=(1, 1, 1), intensity=(1, 1, 1), cone_angle=120.0)
    assert not light.is_spot                       # our reader ignores it …
    em = export_light(light)                       # … the reference follows UsdLux
    assert em["type"] == "spot" and em["cutoff_angle"] == em["beam_width"] == 120.0


@pytest.mark.parametrize("kind,fields,attribute", [
    (LightType.SPHERE, {"cone_angle": 20.0, "cone_softness": 0.3}, "cone:softness"),
    (LightType.SPHERE, {"cone_angle": 20.0, "radius": 0.1}, "cone:angle"),
    (LightType.RECT, {"cone_angle": 20.0, "width": 1.0, "height": 1.0}, "cone:angle"),
    (LightType.DISTANT, {"shadow": False}, "shadow:enable"),
    (LightType.DISTANT, {"diffuse": 0.5}, "inputs:diffuse"),
])
def test_what_cannot_be_matched_is_refused(kind, fields, attribute):
    light = _light(kind, radiance=(1, 1, 1), **fields)
    with pytest.raises(ExportError, match=attribute) as e:
        export_light(light)
    assert light.prim_path in str(e.value)


def test_constant_dome():
    light = _light(LightType.DOME, radiance=(0.5, 0.6, 0.7))
    assert export_light(light) == {"type": "constant",
                                   "radiance": {"type": "rgb", "value": [0.5, 0.6, 0.7]}}


# --- the dome texture: USD/OpenEXR lat-long (our reader) → Mitsuba's envmap -------------
def mitsuba_lookup(image: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Mitsuba 3's envmap lookup (src/emitters/envmap.cpp: direction_to_uv, the half-texel
    shift, bilinear over (W + 1) × H with the first column repeated) of local directions."""
    h, w = image.shape[:2]
    padded = np.concatenate([image, image[:, :1]], axis=1)
    u = np.arctan2(d[..., 0], -d[..., 2]) / (2 * np.pi) - 0.5 / w
    v = np.arccos(np.clip(d[..., 1], -1, 1)) / np.pi
    x, y = (u - np.floor(u)) * w, v * (h - 1)
    i, j = np.minimum(x.astype(int), w - 1), np.minimum(y.astype(int), h - 2)
    fx, fy = (x - i)[..., None], (y - j)[..., None]
    top = padded[j, i] * (1 - fx) + padded[j, i + 1] * fx
    bottom = padded[j + 1, i] * (1 - fx) + padded[j + 1, i + 1] * fx
    return top * (1 - fy) + bottom * fy


def our_lookup(image: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Our reader's lookup (dome.latlong_uv, GL bilinear: texel centres at +½, u wraps,
    v clamps)."""
    h, w = image.shape[:2]
    uv = latlong_uv(d)
    x, y = uv[..., 0] * w - 0.5, np.clip(uv[..., 1] * h - 0.5, 0, h - 1)
    i0, j0 = np.floor(x).astype(int), np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = (x - i0)[..., None], (y - j0)[..., None]
    i0, i1 = i0 % w, (i0 + 1) % w
    top = image[j0, i0] * (1 - fx) + image[j0, i1] * fx
    bottom = image[j0 + 1, i0] * (1 - fx) + image[j0 + 1, i1] * fx
    return top * (1 - fy) + bottom * fy


def _spot_texture(w=64, h=32, i0=41, j0=9):
    img = np.full((h, w, 3), 0.1, np.float32)
    img[j0, i0] = (50.0, 40.0, 30.0)
    return img, latlong_direction((i0 + 0.5) / w, (j0 + 0.5) / h)


def test_bright_texel_lies_at_the_same_direction_in_both_conventions():
    img, d = _spot_texture()
    remapped = mitsuba_envmap(img)
    assert remapped.shape == (2 * img.shape[0] + 1,) + img.shape[1:]
    np.testing.assert_allclose(our_lookup(img, d), (50, 40, 30), rtol=1e-5)
    np.testing.assert_allclose(mitsuba_lookup(remapped, d), (50, 40, 30), rtol=1e-5)
    # the spot's centre is Mitsuba's brightest direction too
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(20000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    best = dirs[np.argmax(mitsuba_lookup(remapped, dirs)[:, 0])]
    assert np.degrees(np.arccos(best @ d)) < 360 / 64


def test_remapped_lookup_equals_ours_everywhere():
    rng = np.random.default_rng(2)
    img = rng.random((16, 32, 3)).astype(np.float32)
    dirs = rng.normal(size=(5000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs = np.concatenate([dirs, [[0, 1, 0], [0, -1, 0], [0, 0, -1]]])   # poles, the seam
    np.testing.assert_allclose(mitsuba_lookup(mitsuba_envmap(img), dirs),
                               our_lookup(img, dirs), atol=2e-5)


def test_textured_dome_exports_the_scaled_image_and_its_rotation(tmp_path):
    from delegate.bench.sky import write_sky
    sky = write_sky(tmp_path / "sky.exr")
    stage = plane_stage()
    dome = L.dome_light(stage, "/World/dome", 2.0, texture=sky, rotate_y_deg=120.0)
    UsdGeom.Xformable(dome.GetPrim()).AddRotateXOp().Set(15.0)
    snap, cam = read(stage, 8)
    scene = export_scene(snap, cam, 8)
    (name, image), = scene.images.items()
    em = next(v for k, v in scene.description.items() if k.startswith("emitter"))
    assert em["type"] == "envmap" and em["filename"] == f"<image:{name}>"
    from delegate.io.texture_image import read_texture_image
    src = read_texture_image(str(sky), "auto")[::-1, :, :3]
    np.testing.assert_allclose(image[1::2], 2.0 * src, rtol=1e-6)
    light = snap.lights[0]
    np.testing.assert_allclose(np.asarray(em["to_world"]["matrix"]),
                               dome_rotation(light.world_from_light), atol=1e-12)
    # a world direction reads the texel our renderer reads through the dome's rotation
    r = dome_rotation(light.world_from_light)[:3, :3]
    world = np.array([[0.3, 0.5, -0.81], [-0.9, 0.1, 0.42]])
    world /= np.linalg.norm(world, axis=1, keepdims=True)
    np.testing.assert_allclose(mitsuba_lookup(image, world @ r), 2.0 * our_lookup(src, world @ r),
                               rtol=1e-5)


def test_image_bytes_enter_the_cache_key():
    a = MitsubaScene({"type": "scene"}, images={"dome_0": np.zeros((3, 4, 3), np.float32)})
    b = MitsubaScene({"type": "scene"}, images={"dome_0": np.ones((3, 4, 3), np.float32)})
    assert a.digest() != b.digest()
    assert MitsubaScene({"type": "scene"}).digest() == MitsubaScene({"type": "scene"}).digest()
