"""Property-based fuzzing (Hypothesis, bounded examples) of the submit schema and of the
frame-spec parser: no input answers 500, none takes more than a bounded time or memory."""

from __future__ import annotations

import json
import math
import resource
import time
import tracemalloc
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from delegate.errors import SettingsError
from delegate.record import MAX_FRAMES, parse_frames
from service.config import ServiceConfig
from service.db import Database
from service.queue import ChunkQueue

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette's httpx deprecation notice
    from fastapi.testclient import TestClient

pytestmark = pytest.mark.timeout(300)
FUZZ = settings(max_examples=150, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
MiB = 2**20

# --- the frame-spec parser -------------------------------------------------------------
numbers = st.one_of(st.integers(-10**12, 10**12).map(str),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.sampled_from(["inf", "-inf", "nan", "1e300", "-0", "1e-300", "0.1"]))
ranges = st.builds(lambda a, b, s: f"{a}:{b}" + (f"x{s}" if s else ""), numbers, numbers,
                   st.one_of(st.none(), numbers))
specs = st.one_of(
    st.text(alphabet="0123456789:x,.-+eEinfa \t", max_size=40),
    st.lists(st.one_of(numbers, ranges), min_size=1, max_size=6).map(",".join),
    st.text(max_size=30))


@FUZZ
@given(specs)
def test_any_frame_spec_is_parsed_or_refused_within_bounds(spec):
    parse_frames("1")  # pxr imported outside the measurement
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        times = parse_frames(spec)
    except SettingsError as e:
        times = None
        assert str(e).startswith("--frames ") and "\n" not in str(e)
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 3.0
    assert peak < 16 * MiB  # 100,000 floats and their list at most
    if times is not None:
        assert 1 <= len(times) <= MAX_FRAMES
        assert all(math.isfinite(t) for t in times)


# --- the submit schema -----------------------------------------------------------------
@pytest.fixture(scope="module")
def client(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    (root / "shot.usda").write_text("#usda 1.0\n")
    cfg = ServiceConfig(data_dir=str(root / "data"), input_roots=(str(root),),
                        output_roots=(str(root / "renders"),)).validate()
    db = Database(cfg.resolved_db_url).create_all()
    queue = ChunkQueue(cfg.resolved_queue_url, cfg.queue_name)
    from service.api import create_app
    c = TestClient(create_app(cfg, db, queue), base_url="http://127.0.0.1",
                   raise_server_exceptions=False)
    c.root = root
    yield c
    queue.close()
    db.dispose()


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats(allow_nan=False)
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=12)
hostile_text = st.one_of(st.text(max_size=40), st.sampled_from(
    ["\ud800", "a\x00b", "x" * 5000, "/etc/passwd", "../../x", "#" * 10, "f.####.exr",
     "/World/cam", "main_cam", "1:100000000", "inf", "", " "]))
sizes = st.one_of(st.integers(-2**40, 2**40), st.sampled_from([0, 15, 16, 16384, 16385, 2**31]))
names = st.one_of(hostile_text, st.sampled_from(["color", "depth", "proxy", "render", "guide",
                                                 "/World", "/World/main_cam"]))
pairs = st.dictionaries(
    st.one_of(st.text(max_size=10), st.sampled_from(
        ["pixelSamples", "width", "exrType", "attenuation", "cubeFaceSize", "strict"])),
    st.one_of(st.text(max_size=10), st.sampled_from(["1", "0", "none", "99", "-1", "1e9",
                                                     "paper", "half", "\ud800"])), max_size=4)
PLAUSIBLE = {"width": sizes, "height": sizes, "chunk": sizes, "priority": sizes,
             "frames": specs, "purposes": st.lists(names, max_size=4),
             "aovs": st.lists(names, max_size=4), "mask": st.lists(names, max_size=3),
             "settings": pairs, "environment": pairs, "camera": names,
             "render_settings_prim": names, "complexity": names}
FIELDS = ["usd_path", "output_pattern", "frames", "default_time", "camera", "width", "height",
          "purposes", "complexity", "render_settings_prim", "mask", "session_layer",
          "disable_camera_light", "aovs", "settings", "environment", "name", "chunk",
          "priority", "unknown_field"]


@st.composite
def bodies(draw):
    """A valid submission with a few fields replaced by anything JSON can carry."""
    body = {"usd_path": "shot.usda", "output_pattern": "renders/f.####.exr",
            "frames": "1:3", "width": 32, "height": 32, "chunk": 2}
    for field in draw(st.lists(st.sampled_from(FIELDS), min_size=1, max_size=3, unique=True)):
        anything = st.one_of(json_values, hostile_text)
        body[field] = draw(st.one_of(PLAUSIBLE[field], anything) if field in PLAUSIBLE
                           else anything)
    if draw(st.booleans()):  # a distinct output, so valid bodies are accepted, not 409
        body.setdefault("output_pattern", "renders/f.####.exr")
        if body["output_pattern"] == "renders/f.####.exr":
            body["output_pattern"] = f"renders/{draw(st.uuids()).hex}.####.exr"
    return body


@FUZZ
@given(bodies())
def test_no_submission_answers_500_or_takes_unbounded_time(client, body):
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    r = client.post("/api/jobs", content=json.dumps(body),
                    headers={"content-type": "application/json"})
    assert r.status_code in (200, 201, 400, 403, 409, 413, 422), (body, r.text)
    assert time.perf_counter() - t0 < 3.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss < 64 * 1024  # KiB
    detail = r.json().get("detail")
    if r.status_code >= 400:
        assert isinstance(detail, str) and "\n" not in detail and len(detail) < 2000


@FUZZ
@given(st.binary(max_size=200))
def test_raw_bytes_never_answer_500(client, raw):
    r = client.post("/api/jobs", content=raw, headers={"content-type": "application/json"})
    assert r.status_code in (400, 403, 409, 422, 201), r.text
