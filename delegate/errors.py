"""Typed errors of the delegate. Every message names the file or prim path it is about.

Foreign errors (Tf, moderngl, EGL, OpenEXR) are wrapped once at the boundary with
``raise … from e`` so the CLI can print one line and exit 1.
"""

from __future__ import annotations


class HdJadeError(Exception):
    """Base of every error the delegate raises on purpose (user-facing, one line)."""


class StageOpenError(HdJadeError):
    """A USD file could not be opened or composed."""

    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: cannot open stage: {reason}")
        self.path = path


class PrimDataError(HdJadeError):
    """Authored data on a prim is unusable (NaN points, indices out of range, ...)."""

    def __init__(self, prim_path: str, attribute: str, reason: str):
        super().__init__(f"<{prim_path}>.{attribute}: {reason}")
        self.prim_path = prim_path
        self.attribute = attribute


class CameraError(HdJadeError):
    """The requested camera does not exist or is not a camera."""


class SettingsError(HdJadeError):
    """A render setting has an unknown key or a value out of range."""


class GLContextError(HdJadeError):
    """No OpenGL 4.3+ context could be created through EGL."""


class ShaderCompileError(HdJadeError):
    """A GLSL file failed to compile; names the source file and line."""

    def __init__(self, path: str, line: int | None, log: str):
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: shader compile error: {log.strip()}")
        self.path = path
        self.line = line
        self.log = log


class OutputError(HdJadeError):
    """An output path is invalid or an image could not be written."""


class EmptyRenderError(HdJadeError):
    """A frame drew nothing (no visible geometry, or none in view) and strict mode is on."""


class FrameTooLargeError(HdJadeError):
    """A frame whose smallest working set (two image bands and one tile's targets) needs
    more memory than the machine has; the message says how much."""


class ExportError(HdJadeError):
    """A snapshot holds something the Mitsuba reference exporter cannot express (the
    message names the prim and the attribute)."""


class InputRefused(HdJadeError):
    """A file a render would open is refused before it is opened: it lies outside the
    allowed input roots, or it is not a regular file (a FIFO, a device, a socket would
    block or never end). The message names the file and what named it."""

    def __init__(self, kind: str, path: str, referrer: str | None, reason: str):
        via = f" (named by {referrer})" if referrer else ""
        super().__init__(f"input {kind} {path!r}{via} {reason}")
        self.path, self.referrer = path, referrer
