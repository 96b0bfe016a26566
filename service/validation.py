"""Validation at the API boundary: text fields, and a job's options by the renderer's rules.

Who calls it: ``schemas.py`` (the text types, checked while the request is parsed) and
``jobs.Jobs.validate`` (``check_options``: the renderer's own rules — ``RenderSettings``,
``parse_frames``, ``output_path``, the AOV table, USD's path grammar — so that whatever
``hdjade record`` would reject answers 422 at submit, naming the field, instead of failing
at render time). Nothing here opens a stage or a GL context.
"""

from __future__ import annotations

import os
import re
from typing import Annotated

from pydantic import AfterValidator, StringConstraints

from .errors import JobSpecError

MAX_PATH = 4096          # bytes, Linux PATH_MAX
MAX_NAME = 255           # bytes of one file name, Linux NAME_MAX
MAX_PRIM_PATH = 1024     # characters of a camera, mask or render-settings prim path
MAX_FRAME_SPEC = 10_000  # characters of a frame spec
MAX_SETTINGS = 64        # --set pairs per job
MAX_LIST = 256           # items of aovs, purposes, mask
MAX_PRIORITY = 1000      # priorities lie in -MAX_PRIORITY..MAX_PRIORITY
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_SURROGATE = re.compile(r"[\ud800-\udfff]")
USD_PURPOSES = ("default", "render", "proxy", "guide")
SERVICE_FOLDERS = ("thumbs", "logs")  # the service's own folders in its data folder


def clean_text(value: str) -> str:
    """Reject what no path, name or setting may hold: NUL and other control characters
    (PostgreSQL cannot store NUL; they forge log lines), and lone surrogates (not
    encodable as UTF-8: they made every later response about the job fail)."""
    m = _SURROGATE.search(value)
    if m:
        raise ValueError(f"lone surrogate U+{ord(m.group()):04X} at position {m.start()} "
                         "(text must be valid Unicode)")
    m = _CONTROL.search(value)
    if m:
        raise ValueError(f"control character U+{ord(m.group()):04X} at position {m.start()}")
    return value


def text(max_length: int, min_length: int = 0):
    """A str type for the request schema: bounded length, clean code points."""
    return Annotated[str, StringConstraints(min_length=min_length, max_length=max_length),
                     AfterValidator(clean_text)]


PathText = text(MAX_PATH, 1)
PrimText = text(MAX_PRIM_PATH, 1)
NameText = text(200)
SpecText = text(MAX_FRAME_SPEC)
KeyText = text(64, 1)
ValueText = text(1024)
ShortText = text(64, 1)


def check_options(opts, data_dir: str | None = None) -> None:
    """The renderer's rules on a RecordOptions, without a stage; JobSpecError names the
    field. (Settings from the file — a render settings prim — are checked when read.)"""
    from delegate.errors import HdJadeError
    from delegate.frame import AOV_CHANNELS
    from delegate.record import resolve_settings

    _check_list("aovs", opts.aovs, AOV_CHANNELS, required=True)
    _check_list("purposes", opts.purposes, USD_PURPOSES)
    try:
        resolve_settings(opts)
    except HdJadeError as e:
        raise JobSpecError(str(e)) from e
    _check_prim("camera", opts.camera, names_allowed=True)
    _check_prim("render_settings_prim", opts.render_settings_prim)
    for i, path in enumerate(opts.mask):
        _check_prim(f"mask[{i}]", path)
    check_output_name(opts.output_pattern, data_dir)


def _check_list(field: str, values, known, required: bool = False) -> None:
    if required and not values:
        raise JobSpecError(f"{field}: at least one is needed")
    if len(values) > MAX_LIST:
        raise JobSpecError(f"{field}: at most {MAX_LIST} items")
    for v in values:
        if v not in known:
            raise JobSpecError(f"{field}: unknown {v!r} (known: {', '.join(known)})")
    if len(set(values)) != len(values):
        raise JobSpecError(f"{field}: listed twice: {sorted(values)}")


def _check_prim(field: str, value: str | None, names_allowed: bool = False) -> None:
    """A prim path (``/World/cam``) — or, for the camera, a bare prim name (``main_cam``),
    as usdrecord's ``--camera`` takes."""
    if value is None:
        return
    from pxr import Sdf
    if names_allowed and Sdf.Path.IsValidIdentifier(value):
        return
    path = Sdf.Path(value) if Sdf.Path.IsValidPathString(value) else None
    if path is None or not (path.IsAbsolutePath() and path.IsPrimPath()):
        kind = "an absolute prim path or a prim name" if names_allowed else \
            "an absolute prim path"
        raise JobSpecError(f"{field}: {value[:80]!r} is not {kind}")


def check_output_name(pattern: str, data_dir: str | None) -> None:
    """What the service writes is EXR frames, nothing else: the name ends in ``.exr`` and
    is not hidden (``.name`` is the temp files' namespace); the folder is not one of the
    service's own folders (thumbnails, logs). Its databases are safe by the first rule and
    by ``claims.check_free`` (nothing that exists is ever replaced)."""
    folder, name = os.path.split(pattern)
    if not name.lower().endswith(".exr") or len(name) <= 4:
        raise JobSpecError(f"output_pattern: {name[:80]!r} must be a file name ending in .exr")
    if name.startswith("."):
        raise JobSpecError(f"output_pattern: {name[:80]!r}: names starting with '.' are "
                           "reserved for temp files")
    if data_dir:
        data = os.path.realpath(data_dir)
        own = [os.path.join(data, sub) for sub in SERVICE_FOLDERS]
        if any(folder == d or folder.startswith(d + os.sep) for d in own):
            raise JobSpecError(f"output_pattern: {pattern[:200]!r} is inside one of the "
                               "service's own folders (thumbs, logs)")


def check_frame_paths(paths) -> None:
    """Every frame's file name fits the file system (a time code of 1e300 is a 300-digit
    name)."""
    for path in paths:
        name = os.path.basename(path)
        if len(name.encode()) > MAX_NAME or len(path.encode()) > MAX_PATH:
            raise JobSpecError(f"output_pattern: frame file {name[:60]!r}… is longer than "
                               f"the file system allows ({MAX_NAME} bytes a name)")


def printable(value):
    """A value read back from the database, made encodable: a lone surrogate stored by an
    earlier version becomes its ``\\udXXX`` escape, so no response about it can fail."""
    if isinstance(value, str):
        return value if value.isascii() or not _SURROGATE.search(value) else \
            value.encode("utf-8", "backslashreplace").decode("utf-8")
    if isinstance(value, dict):
        return {printable(k): printable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [printable(v) for v in value]
    return value
