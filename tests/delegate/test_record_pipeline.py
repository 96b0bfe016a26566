"""The Recorder's frame pipeline: the next frame renders while this one is written, frames
too big to hold stream to the file, and an error stays with the frame it belongs to."""

import numpy as np
import pytest

from delegate.errors import HdJadeError
from delegate.io.exr import read_exr
from delegate.record import Recorder, RecordOptions


def options(usd, out, **kw):
    return RecordOptions(str(usd), str(out), frames="1:3", width=40,
                         aovs=("color", "depth"), **kw)


def test_pipelined_frames_equal_frames_rendered_one_by_one(ctx, animated_usd, tmp_path):
    with Recorder(options(animated_usd, tmp_path / "p.#.exr")) as rec:
        stats = list(rec.record())
        alone = [rec.render(t) for t in rec.times()]
    assert [s["time"] for s in stats] == [1.0, 2.0, 3.0]
    for f, frame in zip((1, 2, 3), alone):
        ch, _ = read_exr(tmp_path / f"p.{f}.exr")
        np.testing.assert_array_equal(ch["R"], frame["color"][..., 0].astype(np.float32))
        np.testing.assert_array_equal(ch["depth.Z"], frame["depth"][..., 0])
    assert len({float(read_exr(tmp_path / f"p.{f}.exr")[0]["A"].argmax()) for f in (1, 3)}) == 2


def test_a_frame_rendered_ahead_for_another_time_is_dropped(ctx, animated_usd, tmp_path):
    with Recorder(options(animated_usd, tmp_path / "d.#.exr")) as rec:
        rec.render_frame(1.0, next_time=2.0)
        rec.render_frame(3.0)                      # not the frame rendered ahead
        expected = rec.render(3.0)
    ch, _ = read_exr(tmp_path / "d.3.exr")
    np.testing.assert_array_equal(ch["A"], expected["color"][..., 3].astype(np.float32))
    assert not (tmp_path / "d.2.exr").exists()


def test_an_error_ahead_belongs_to_the_next_frame(ctx, animated_usd, tmp_path, monkeypatch):
    with Recorder(options(animated_usd, tmp_path / "e.#.exr")) as rec:
        real = rec.pipeline.submit

        def failing(t, *a):
            if t == 2.0:
                raise HdJadeError("</World/ball>: broken at frame 2")
            return real(t, *a)
        monkeypatch.setattr(rec.pipeline, "submit", failing)
        assert rec.render_frame(1.0, next_time=2.0)["time"] == 1.0   # written, not failed
        assert (tmp_path / "e.1.exr").exists()
        with pytest.raises(HdJadeError, match="frame 2"):
            rec.render_frame(2.0)


def test_frames_beyond_the_memory_budget_stream_the_same_file(ctx, animated_usd, tmp_path,
                                                               monkeypatch):
    with Recorder(options(animated_usd, tmp_path / "w.#.exr")) as rec:
        rec.render_frame(2.0)
    from delegate.render import memory
    monkeypatch.setattr(memory, "FRAME_BUDGET_BYTES", 40 * 20 * 8)    # a few rows per band
    with Recorder(options(animated_usd, tmp_path / "s.#.exr")) as rec:
        assert rec.pipeline.streams(2.0, rec.options.aovs, rec.half)
        stats = rec.render_frame(2.0)
    assert stats["tiles"] > 1
    whole, _ = read_exr(tmp_path / "w.2.exr")
    streamed, header = read_exr(tmp_path / "s.2.exr")
    assert header["hdjade:timeCode"] == 2.0
    for name in whole:
        np.testing.assert_allclose(streamed[name], whole[name], rtol=0, atol=1e-3, err_msg=name)
