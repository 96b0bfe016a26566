"""Exporter: structure (pure) and agreement of a Lambert sphere with the analytic value
and with our rasterizer within 1% over the lit interior (cached reference)."""

import math

import numpy as np
import pytest

from delegate.bench import scenes as S
from delegate.bench.reference_cases import (
    LAMBERT_ALBEDO,
    LAMBERT_TO_LIGHT,
    case_snapshot,
)
from delegate.reference import metrics as M
from delegate.reference.mitsuba_export import ExportOptions, export_scene

AGREEMENT = 0.01            # 1%: the threshold for the lit interior
MIN_COS = 0.1               # lit interior: n·L above this (away from the terminator)


def test_camera_fov_is_horizontal_and_matches_the_window():
    snap, cam, _ = case_snapshot("lambert_sphere")
    sensor = export_scene(snap, cam, 64, 32).description["sensor"]
    assert sensor["fov_axis"] == "x"
    half = cam.horizontal_aperture / 2 / cam.focal_length * 2.0   # Fit: 2:1 widens x
    assert sensor["fov"] == pytest.approx(math.degrees(2 * math.atan(half)))
    assert sensor["film"]["rfilter"]["type"] == "box"
    assert (sensor["film"]["width"], sensor["film"]["height"]) == (64, 32)


def test_light_and_medium_units():
    snap, cam, light = case_snapshot("sphere_back_skin1")
    d = export_scene(snap, cam, 32).description
    em = d["emitter_0"]
    assert em["type"] == "directional"
    assert np.allclose(em["direction"], -light.to_light)
    assert em["irradiance"]["value"] == [S.IRRADIANCE] * 3
    shape = d["shape_World_sphere_0"]
    medium = shape["interior"]
    trans = snap.material_of(snap.meshes[0]).translucent
    sigma_t = trans.sigma_s_scene + trans.sigma_a_scene
    assert max(medium["sigma_t"]["value"]) == pytest.approx(1.0)
    assert np.allclose(np.array(medium["sigma_t"]["value"]) * medium["scale"], sigma_t)
    assert np.allclose(medium["albedo"]["value"], trans.sigma_s_scene / sigma_t)
    assert shape["bsdf"]["type"] == "null"
    rough = export_scene(snap, cam, 32, options=ExportOptions(boundary="dielectric"))
    assert rough.description["shape_World_sphere_0"]["bsdf"]["int_ior"] == trans.ior


def test_digest_changes_with_the_scene():
    snap, cam, _ = case_snapshot("lambert_sphere")
    a, b = export_scene(snap, cam, 32), export_scene(snap, cam, 32)
    assert a.digest() == b.digest()
    assert export_scene(snap, cam, 33).digest() != a.digest()


@pytest.mark.gl
def test_lambert_sphere_agrees_with_analytic_and_rasterizer(cached_reference, renderer_factory):
    ref, _ = cached_reference("lambert_sphere")
    snap, cam, _light = case_snapshot("lambert_sphere")
    frame = renderer_factory(width=48, pixel_samples=4).render(snap, cam,
                                                               aovs=("color", "normal"))
    cos = frame["normal"] @ LAMBERT_TO_LIGHT
    lit = M.regions(frame["color"][..., 3], frame["normal"])["interior"] & (cos > MIN_COS)
    analytic = (LAMBERT_ALBEDO / np.pi * S.IRRADIANCE * np.maximum(cos, 0))[..., None]
    ours = frame["color"][..., :3]
    for name, img in (("reference", ref.image), ("ours", ours)):
        ratio = M.mean_ratio(img, np.repeat(analytic, 3, axis=2), lit)
        assert np.allclose(ratio, 1.0, atol=AGREEMENT), (name, ratio)
    assert np.allclose(M.mean_ratio(ours, ref.image, lit), 1.0, atol=AGREEMENT)
    assert M.relmse(ours, ref.image, lit) < AGREEMENT ** 2


def test_chunked_reference_resumes_to_the_same_image(tmp_path, monkeypatch):
    """A chunked render stopped after two of four chunks resumes from its .partial.exr and
    ends equal (to half-float precision) to one run straight through; halves = mean of
    their chunks (seeds 2, 4 | 3, 5)."""
    import importlib.util

    from tests.conftest import require
    require(importlib.util.find_spec("mitsuba") is not None,
            "Mitsuba 3 is not installed (pip install 'hdjade[reference]')")
    from delegate.reference import render as R
    snap, cam, _ = case_snapshot("lambert_sphere")
    scene = export_scene(snap, cam, 16)
    straight = R.render_reference(scene, 16, tmp_path / "a", chunk_spp=4, pixel_type="half")
    mi = R.mitsuba()
    real, calls = mi.render, []

    def stopping(*a, **k):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(k["seed"])
        return real(*a, **k)
    monkeypatch.setattr(mi, "render", stopping)
    with pytest.raises(KeyboardInterrupt):
        R.render_reference(scene, 16, tmp_path / "b", chunk_spp=4, pixel_type="half")
    partial = next((tmp_path / "b").glob("*.partial.exr"))
    assert not list((tmp_path / "b").glob("*[0-9a-f].exr"))          # no final file yet
    monkeypatch.setattr(mi, "render", lambda *a, **k: calls.append(k["seed"]) or real(*a, **k))
    resumed = R.render_reference(scene, 16, tmp_path / "b", chunk_spp=4, pixel_type="half")
    assert calls == [2, 3, 4, 5] and not partial.exists()
    assert resumed.spp == straight.spp == 16
    for x, y in ((resumed.image, straight.image), (resumed.half_a, straight.half_a),
                 (resumed.half_b, straight.half_b)):
        np.testing.assert_allclose(x, y, rtol=2e-3, atol=1e-4)
    assert np.abs(resumed.half_a - resumed.half_b).max() > 0          # independent halves
    reread = R.load_reference(resumed.path)
    np.testing.assert_allclose(reread.image, (reread.half_a + reread.half_b) / 2,
                               rtol=2e-3, atol=1e-4)
