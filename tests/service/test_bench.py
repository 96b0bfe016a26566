"""`hdjade bench service` on a tiny shot: both sides run and the frames are identical."""

from __future__ import annotations

import pytest

from service.bench import format_result, run_service_bench

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(180)]


def test_service_bench_reports_fps_ratio_and_latency(tmp_path):
    result = run_service_bench(tmp_path, workers=1, frames=4, size=16, repeats=1)
    assert result["identical_frames"] is True
    assert result["record_fps"] > 0 and result["service_fps"] > 0
    assert result["ratio"] == pytest.approx(result["record_s"] / result["service_s"], rel=1e-2)
    assert 0 < result["first_frame_latency_s"] <= result["service_s"]
    assert "ratio" in format_result(result) and "first frame" in format_result(result)
