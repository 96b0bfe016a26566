"""The service's one boundary with the renderer (``delegate.record``).

Jobs store ``RecordOptions`` as JSON; this module converts both ways, expands a job's frame
list into (time code, output path) pairs with the renderer's own rules, checks finished
frames and removes the temp files a killed render server leaves behind. ``delegate.record``
is imported lazily so the API process never loads pxr or GL until it must.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path

from .errors import JobSpecError

# delegate/io/exr.py writes through tempfile.mkstemp(prefix=f".{stem}.", suffix=".tmp.exr")
# in the output folder; mkstemp's random part is 8 characters of [a-z0-9_].
_TEMP_SUFFIX = r"\.[a-z0-9_]{8}\.tmp\.exr"
_TUPLE_FIELDS = ("purposes", "mask", "aovs")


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
    if "settings" in values and values["settings"] is not None:
        values["settings"] = _settings_tuple(values["settings"])
    try:
        return record.RecordOptions(**values)
    except TypeError as e:
        raise JobSpecError(f"record options: {e}") from e


def options_to_dict(options) -> dict:
    data = dataclasses.asdict(options)
    for key in _TUPLE_FIELDS:
        data[key] = list(data[key])
    data["settings"] = [list(p) for p in data["settings"]]
    return data


def options_key(options: dict) -> str:
    """Stable identity of a warm Recorder: everything but the frame list."""
    body = {k: v for k, v in options.items() if k not in ("frames", "default_time")}
    return json.dumps(body, sort_keys=True)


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


def check_settings(options) -> None:
    """Reject unknown ``--set`` keys and bad values at submit time (no GL needed)."""
    from delegate.errors import HdJadeError
    from delegate.settings import RenderSettings

    try:
        RenderSettings().with_overrides(dict(options.settings))
    except HdJadeError as e:
        raise JobSpecError(str(e)) from e


def frame_is_done(path: str, size: tuple[int, int], aovs, not_before: float | None) -> bool:
    """The renderer's check (EXR parses with the expected size and channels), plus: the file
    must be newer than this job's first attempt at the frame, so a stale output of an
    earlier job is never mistaken for a finished frame. ``not_before`` None = no age check."""
    try:
        mtime = os.stat(path).st_mtime
    except OSError:
        return False
    if not_before is not None and mtime < not_before - 2.0:  # 2 s: NFS clock slack
        return False
    return bool(record_module().frame_is_done(path, size[0], size[1], tuple(aovs)))


def stale_temp_files(path: str) -> list[Path]:
    """Temp files the EXR writer may have left for ``path`` when its process was killed."""
    out = Path(path)
    if not out.parent.is_dir():
        return []
    pattern = re.compile(r"\." + re.escape(out.stem) + _TEMP_SUFFIX + r"\Z")
    return [p for p in out.parent.iterdir() if pattern.match(p.name)]


def remove_stale_temp_files(paths) -> int:
    count = 0
    for path in paths:
        for tmp in stale_temp_files(path):
            tmp.unlink(missing_ok=True)
            count += 1
    return count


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
