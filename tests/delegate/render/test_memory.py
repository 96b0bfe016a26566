"""Frame memory: tile shapes within the budgets, and a frame that cannot fit says what it
would need."""

import pytest

from delegate.errors import FrameTooLargeError
from delegate.render import memory
from delegate.render.tiling import FRAME_BUDGET_BYTES, TARGET_BUDGET_BYTES


def test_tiles_and_bands_stay_within_their_budgets():
    per_sample = 100                                       # attachments + depth + G-buffer
    w, h = memory.tile_shape(16384, 16384, 2, per_sample, ("color",), True, 0, 16384, True)
    assert w * h * 4 * per_sample <= TARGET_BUDGET_BYTES
    band = 16384 * h * memory.pixel_bytes(("color",), True)
    assert 2 * band <= FRAME_BUDGET_BYTES
    assert memory.frame_streams(16384, 16384, ("color",), True)
    assert not memory.frame_streams(4096, 4096, ("color",), True)     # 128 MiB: held whole


def test_a_frame_too_big_for_the_machine_names_the_memory_it_needs(monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2**30)
    with pytest.raises(FrameTooLargeError, match=r"1000000000×16 frame of color, depth needs "
                                                 r"\d+\.\d GiB .* than the 1\.0 GiB available"):
        memory.tile_shape(10**9, 16, 1, 20, ("color", "depth"), False, 0, 16384, True)
