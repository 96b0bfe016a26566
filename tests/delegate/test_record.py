"""``delegate/record.py``: settings resolve once, lowest first: defaults < environment <
file (render settings prim) < flags."""

from __future__ import annotations

import pytest
from pxr import Gf, Usd, UsdRender

from delegate.errors import SettingsError
from delegate.record import RecordOptions, resolve_settings


@pytest.fixture
def stage_with_prim():
    stage = Usd.Stage.CreateInMemory()
    UsdRender.Settings.Define(stage, "/Render/s").CreateResolutionAttr(Gf.Vec2i(64, 48))
    return stage


def _options(**kw) -> RecordOptions:
    return RecordOptions("in.usda", "out.exr", **kw)


def test_flags_beat_the_environment(monkeypatch):
    monkeypatch.setenv("HDJADE_SET", "width=40;pixelSamples=3;cubeFaceSize=16")
    s = resolve_settings(_options(width=500, settings=(("pixelSamples", "1"),)))
    assert (s.width, s.pixel_samples, s.cube_face_size) == (500, 1, 16)
    s = resolve_settings(_options())  # nothing given: the environment applies over defaults
    assert (s.width, s.pixel_samples) == (40, 3)


def test_the_file_beats_the_environment_and_flags_beat_the_file(monkeypatch, stage_with_prim):
    monkeypatch.setenv("HDJADE_SET", "width=40;height=30")
    prim = {"render_settings_prim": "/Render/s"}
    s = resolve_settings(_options(**prim), stage_with_prim)
    assert (s.width, s.height) == (64, 48)
    s = resolve_settings(_options(width=500, **prim), stage_with_prim)
    assert (s.width, s.height) == (500, None)   # -w alone: height from the camera aspect
    s = resolve_settings(_options(width=500, height=20, **prim), stage_with_prim)
    assert (s.width, s.height) == (500, 20)
    s = resolve_settings(_options(width=500, settings=(("width", "77"),), **prim),
                         stage_with_prim)
    assert s.width == 77                         # --set is the last flag


def test_a_stored_environment_replaces_the_process_environment(monkeypatch):
    monkeypatch.setenv("HDJADE_SET", "width=40;pixelSamples=3")
    s = resolve_settings(_options(environment=()))      # a service job: the worker's is ignored
    assert (s.width, s.pixel_samples) == (960, 2)
    s = resolve_settings(_options(environment=(("pixelSamples", "4"),)))
    assert s.pixel_samples == 4
    # Defaults left as defaults are not flags; given ones are.
    s = resolve_settings(_options(environment=(("complexity", "medium"),)))
    assert s.complexity == "medium"
    s = resolve_settings(_options(complexity="high", environment=(("complexity", "medium"),)))
    assert s.complexity == "high"
    s = resolve_settings(_options(disable_camera_light=True,
                                  environment=(("cameraLight", "1"),)))
    assert s.camera_light is False


def test_only_the_final_settings_are_validated(monkeypatch):
    monkeypatch.setenv("HDJADE_SET", "width=4")            # invalid alone, hidden by -w
    assert resolve_settings(_options(width=64)).width == 64
    with pytest.raises(SettingsError, match="width: 4 not in"):
        resolve_settings(_options())


@pytest.mark.parametrize("spec, needle", [
    ("inf", "not a finite number"), ("-inf", "not a finite number"),
    ("inf:inf", "not a finite number"), ("1:inf", "not a finite number"),
    ("1:100000000", "more than 100000 frames"), ("1:50000,1:50001", "more than 100000"),
    ("0:1x0.000001", "more than 100000 frames"), ("1:2x0", "invalid frame spec"),
])
def test_frame_specs_are_bounded_before_any_list_exists(spec, needle):
    import tracemalloc

    from delegate.record import parse_frames
    parse_frames("1")  # imports pxr outside the measurement
    tracemalloc.start()
    try:
        with pytest.raises(SettingsError, match=needle):
            parse_frames(spec)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 64 * 1024, f"{spec!r} allocated {peak} bytes before failing"


def test_frame_spec_lengths_match_usd_iteration():
    from delegate.record import parse_frames
    assert parse_frames("1:3") == [1.0, 2.0, 3.0]
    assert parse_frames("10:1x-3") == [10.0, 7.0, 4.0, 1.0]
    assert len(parse_frames("0:1x0.1")) == 11
    assert len(parse_frames("1:100000")) == 100000
    assert parse_frames("5, 1:2") == [5.0, 1.0, 2.0]
