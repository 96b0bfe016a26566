"""The service's one boundary with the renderer (``delegate.record``).

Jobs store ``RecordOptions`` as JSON; this module converts both ways and numbers a job's
frames into (time code, output path) with the renderer's own rules (at most ``MAX_FRAMES``,
bounded before any list exists) without holding them as a list: :class:`JobFrames`. ``delegate.record`` is imported lazily so
the API process never loads pxr or GL until it must.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import re

from .errors import JobSpecError

_TUPLE_FIELDS = ("purposes", "mask", "aovs")
_PAIR_FIELDS = ("settings", "environment")


def record_module():
    from delegate import record
    return record


def options_from_dict(data: dict, record=None):
    """JSON-friendly dict → ``RecordOptions``; unknown keys and bad types → JobSpecError."""
    record = record or record_module()
    known = {f.name for f in dataclasses.fields(record.RecordOptions)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise JobSpecError(f"unknown record option(s): {', '.join(unknown)}")
    values = dict(data)
    for key in _TUPLE_FIELDS:
        if key in values and values[key] is not None:
            values[key] = _str_tuple(key, values[key])
    for key in _PAIR_FIELDS:
        if key in values and values[key] is not None:
            values[key] = _settings_tuple(values[key])
    try:
        return record.RecordOptions(**values)
    except TypeError as e:
        raise JobSpecError(f"record options: {e}") from e


def options_to_dict(options) -> dict:
    data = dataclasses.asdict(options)
    for key in _TUPLE_FIELDS:
        data[key] = list(data[key])
    for key in _PAIR_FIELDS:
        if data[key] is not None:
            data[key] = [list(p) for p in data[key]]
    return data


def options_key(options: dict, job_id: str = "") -> str:
    """Identity of a warm Recorder: the job and everything but its frame list (a Recorder
    is never shared by two jobs: nothing one job loaded can change another's frames)."""
    body = {k: v for k, v in options.items() if k not in ("frames", "default_time")}
    return json.dumps([job_id, body], sort_keys=True)


class JobFrames:
    """A job's frames as the renderer numbers them: index → (time code, output path),
    computed from its frame spec and pattern (``delegate.frames``), never stored as a list.
    Every frame lies in one folder (placeholders live in the file name)."""

    def __init__(self, options):
        from delegate.errors import HdJadeError
        from delegate.frames import OutputNames, frame_list
        try:
            self.times = frame_list(options.frames, options.default_time)
            self.names = OutputNames(options.output_pattern, options.frames is not None)
        except HdJadeError as e:
            raise JobSpecError(str(e)) from e
        self.folder = os.path.dirname(options.output_pattern)

    def __len__(self) -> int:
        return len(self.times)

    def time_code(self, index: int) -> float | None:
        """None for USD's default time (NaN), as the frame rows store it."""
        t = self.times[index]
        return None if math.isnan(t) else t

    def path(self, index: int) -> str:
        return self.names(self.times[index])

    def paths(self, start: int = 0, stop: int | None = None) -> list[str]:
        stop = len(self) if stop is None else min(stop, len(self))
        if start == 0 and stop == len(self):
            return [self.names(t) for t in self.times]
        return [self.names(self.times[i]) for i in range(start, stop)]

    def longest_paths(self) -> list[str]:
        """The paths of the first and last frame of each part: the longest names."""
        return [self.names(t) for t in self.times.extremes()]


def job_frames(options) -> JobFrames:
    """The frames of a job's options; a spec selecting no frame or mapping two frames to
    one file is a JobSpecError."""
    frames = JobFrames(options)
    if len(frames) == 0:
        raise JobSpecError(f"frame spec {options.frames!r} selects no frames")
    return frames


@functools.lru_cache(maxsize=32)
def stored_frames(job_id: str, options_json: str) -> JobFrames:
    """The frames of a stored job (workers claiming its chunks, views paging it), computed
    once per process and job."""
    return JobFrames(options_from_dict(json.loads(options_json)))


def _str_tuple(key: str, value) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [p for p in re.split(r"[,\s]+", value) if p]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise JobSpecError(f"record option {key}: expected a list of strings")
    return tuple(value)


def _settings_tuple(value) -> tuple[tuple[str, str], ...]:
    items = value.items() if isinstance(value, dict) else value
    try:
        return tuple((str(k), str(v)) for k, v in items)
    except (TypeError, ValueError) as e:
        raise JobSpecError("record option settings: expected {key: value} pairs") from e
