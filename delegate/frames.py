"""Frame specs and output names: usdrecord's rules, in constant memory.

A frame spec (``1:10``, ``1:10x2``, ``10:1``, comma lists) is a :class:`FrameList`: one
:class:`FrameRange` per part with UsdUtils.TimeCodeRange's own arithmetic (its iterator
takes ``floor((end - start + stride) / stride)`` steps and yields ``start + stride * k``),
so its length and any frame are known without a list: ``inf`` or ``1:100000000`` fail at
once, and the service keeps a 100,000-frame job as a spec, not as 100,000 rows.
:class:`OutputNames` compiles an output pattern's placeholder once (``#``, ``####``,
``###.##``) for the names of a whole sequence.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from .errors import OutputError, SettingsError
from .limits import MAX_FRAMES

_PLACEHOLDER = re.compile(r"(#+)(?:\.(#+))?")


@dataclass(frozen=True)
class FrameRange:
    """``count`` time codes ``start``, ``start + stride``, … (one part of a frame spec)."""

    start: float
    stride: float
    count: int

    def time(self, k: int) -> float:
        return self.start if k == 0 else self.start + self.stride * k


class FrameList(Sequence):
    """The time codes of a frame spec, indexable without expanding it."""

    def __init__(self, parts: tuple[FrameRange, ...]):
        self.parts = tuple(p for p in parts if p.count)
        self._starts, total = [], 0
        for p in self.parts:
            self._starts.append(total)
            total += p.count
        self._len = total

    def __len__(self) -> int:
        return self._len

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(self._len))]
        if i < 0:
            i += self._len
        if not 0 <= i < self._len:
            raise IndexError(i)
        part = max(k for k, s in enumerate(self._starts) if s <= i)
        return self.parts[part].time(i - self._starts[part])

    def __iter__(self):
        for p in self.parts:
            for k in range(p.count):
                yield p.time(k)

    def extremes(self) -> list[float]:
        """The first and last time code of every part (the longest names come from these)."""
        return [t for p in self.parts for t in (p.time(0), p.time(p.count - 1))]


def frame_list(spec: str | None, default_time: bool = False,
               limit: int = MAX_FRAMES) -> FrameList:
    """usdrecord frame specs; without a spec the earliest time code, or USD's default time
    (NaN) with ``default_time``. Bounds must be finite, at most ``limit`` frames in all."""
    if spec is None:
        from pxr import Usd
        code = Usd.TimeCode.Default() if default_time else Usd.TimeCode.EarliestTime()
        return FrameList((FrameRange(code.GetValue(), 1.0, 1),))
    from pxr import Tf, UsdUtils
    parts, total = [], 0
    for part in spec.split(","):
        part = part.strip()
        try:
            r = UsdUtils.TimeCodeRange.CreateFromFrameSpec(part)
        except (Tf.ErrorException, UnicodeError) as e:
            raise SettingsError(f"--frames {_short(spec)}: invalid frame spec "
                                f"{_short(part)}") from e
        parts.append(_range(r, spec, part, limit))
        total += parts[-1].count
        if total > limit:
            raise SettingsError(f"--frames {_short(spec)}: more than {limit} frames")
    if total == 0:
        raise SettingsError(f"--frames {_short(spec)}: no frames")
    return FrameList(tuple(parts))


def parse_frames(spec: str | None, default_time: bool = False,
                 limit: int = MAX_FRAMES) -> list[float]:
    """:func:`frame_list` as a list."""
    return list(frame_list(spec, default_time, limit))


def _range(r, spec: str, part: str, limit: int) -> FrameRange:
    """A TimeCodeRange's steps in O(1), as its iterator counts them."""
    start, end, stride = r.startTimeCode.GetValue(), r.endTimeCode.GetValue(), r.stride
    if not (math.isfinite(start) and math.isfinite(end)):
        raise SettingsError(f"--frames {_short(spec)}: {_short(part)} has a bound that is "
                            "not a finite number")
    if not r.IsValid():
        return FrameRange(start, stride, 0)  # an empty part: no frames
    steps = (end - start + stride) / stride
    if not math.isfinite(steps) or steps >= limit + 1:
        raise SettingsError(f"--frames {_short(spec)}: more than {limit} frames")
    return FrameRange(start, stride, math.floor(steps))


def _short(text: str, keep: int = 60) -> str:
    """A user's text quoted for a one-line message, cut to ``keep`` characters."""
    return repr(text if len(text) <= keep else text[:keep] + "…")


class OutputNames:
    """usdrecord's placeholder rules, compiled once: with frames, exactly one ``#…`` or
    ``#….#…``; without, the path is taken literally."""

    def __init__(self, pattern: str, has_frames: bool):
        self.pattern, self.has_frames = pattern, has_frames
        if not has_frames:
            return
        matches = list(_PLACEHOLDER.finditer(pattern))
        if len(matches) != 1:
            raise OutputError(f"{pattern}: output path must contain exactly one frame "
                              "placeholder ('#', '####' or '###.##') when --frames is given")
        m = matches[0]
        self._head, self._tail = pattern[: m.start()], pattern[m.end():]
        self._ints, self._fracs = len(m.group(1)), len(m.group(2) or "")

    def __call__(self, time_code: float) -> str:
        if not self.has_frames:
            return self.pattern
        if self._fracs:
            text = f"{time_code:0{self._ints + self._fracs + 1}.{self._fracs}f}"
        else:
            text = f"{round(time_code):0{self._ints}d}"
        return self._head + text + self._tail


def output_path(pattern: str, time_code: float, has_frames: bool) -> str:
    """The output path of one frame (:class:`OutputNames` for a whole sequence)."""
    return OutputNames(pattern, has_frames)(time_code)
