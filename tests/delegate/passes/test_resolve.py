"""GPU resolve (glsl/resolve.frag) against its numpy twin (render/aovs.py::resolve_reference,
the filtering the project used before the resolve moved to the GPU): the same
supersamples give the same pixels, for every AOV and sample count."""

import numpy as np
import pytest

from delegate.frame import AOVS, resolve_reference
from tests.delegate.render.snapshots import (
    distant_light,
    lambert,
    perspective_camera,
    snapshot,
    sphere,
)

ALL_AOVS = tuple(AOVS)


def two_spheres():
    """An opaque sphere partly behind another one: silhouettes, occlusion, two prim ids."""
    return snapshot([sphere("/World/a", radius=0.8, material="/Looks/lambert"),
                     sphere("/World/b", radius=0.6, centre=(0.7, 0.3, -0.8))],
                    [distant_light([0.3, 0.5, 1.0], 2.0)], [lambert(albedo=0.6)])


def raw_samples(renderer) -> dict:
    """The forward pass's supersampled attachments, row 0 = top, as float32."""
    out = {}
    for name, tex in zip(renderer.forward.attachments, renderer.forward.target.textures):
        w, h = tex.size
        dt = np.float16 if tex.dtype == "f2" else np.float32
        out[name] = np.frombuffer(tex.read(), dt).reshape(h, w, 4)[::-1].astype(np.float32)
    return out


@pytest.mark.parametrize("samples", [1, 2, 3])
def test_gpu_resolve_equals_numpy_twin(renderer_factory, samples):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    r = renderer_factory(width=40, height=32, pixel_samples=samples, shadow_map_size=256)
    frame = r.render(two_spheres(), cam, aovs=ALL_AOVS)
    expected = resolve_reference(raw_samples(r), samples, ALL_AOVS)
    covered = expected["depth"][..., 0] < 1.0
    assert 0.2 < covered.mean() < 0.8                      # silhouettes are in the picture
    assert set(np.unique(expected["primId"])) == {-1.0, 0.0, 1.0}
    for name in ALL_AOVS:
        got = frame[name]
        assert got.shape == expected[name].shape and got.dtype == np.float32, name
        np.testing.assert_allclose(got, expected[name], rtol=2e-6, atol=1e-7, err_msg=name)
    for exact in ("depth", "primId"):                     # selections, never arithmetic
        assert np.array_equal(frame[exact], expected[exact])


def test_half_output_rounds_the_float_resolve_once(renderer_factory):
    """Half output: colour-like AOVs come back float16, exactly numpy's round-to-nearest of
    the float frame (what the CPU conversion of the EXR writer gave); depth/primId stay
    float32 and identical."""
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    aovs = ("color", "normal", "depth", "primId")
    full = renderer_factory(width=40, height=32).render(two_spheres(), cam, aovs=aovs)
    half = renderer_factory(width=40, height=32).render(two_spheres(), cam, aovs=aovs, half=True)
    assert half["color"].dtype == np.float16 and half["depth"].dtype == np.float32
    for name in ("color", "normal"):
        np.testing.assert_array_equal(half[name], full[name].astype(np.float16), err_msg=name)
    assert np.array_equal(half["depth"], full["depth"])
    assert np.array_equal(half["primId"], full["primId"])


def test_attachments_follow_the_aovs(renderer_factory):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    r = renderer_factory(width=32, height=32)
    r.render(two_spheres(), cam, aovs=("color",))
    assert r.forward.attachments == ("color",)
    assert r.forward.target.bytes_per_texel() == 16 + 4    # RGBA32F + depth
    r.render(two_spheres(), cam, aovs=("color",), half=True)
    assert r.forward.target.bytes_per_texel() == 16 + 4    # samples stay float for a half output
    assert [t.dtype for t in r.resolve._target.textures] == ["f2"]   # the resolved pixels do not
    r.render(two_spheres(), cam, aovs=("depth", "translucency"))
    assert r.forward.attachments == ("color", "translucency", "aux")
