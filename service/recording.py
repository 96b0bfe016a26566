"""The service's one boundary with the renderer (``delegate.record``).

Jobs store ``RecordOptions`` as JSON; this module converts both ways and expands a job's
frame list into (time code, output path) pairs with the renderer's own rules (at most
``MAX_FRAMES``, bounded before any list exists). ``delegate.record`` is imported lazily so
the API process never loads pxr or GL until it must.
"""

from __future__ import annotations

import dataclasses
import json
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


def expand_frames(options) -> list[tuple[float, str]]:
    """(time code, output path) for every frame of the job, by the renderer's rules."""
    from delegate.errors import HdJadeError

    record = record_module()
    try:
        times = record.parse_frames(options.frames, options.default_time)
        has_frames = options.frames is not None
        pairs = [(t, record.output_path(options.output_pattern, t, has_frames)) for t in times]
    except HdJadeError as e:
        raise JobSpecError(str(e)) from e
    if not pairs:
        raise JobSpecError(f"frame spec {options.frames!r} selects no frames")
    paths = [p for _, p in pairs]
    if len(set(paths)) != len(paths):
        raise JobSpecError(f"output pattern {options.output_pattern!r} maps several frames "
                           f"to the same file")
    return pairs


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
