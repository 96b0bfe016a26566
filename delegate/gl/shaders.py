"""GLSL loader: resolves ``#include "file"``, injects ``#define``s after ``#version``,
emits ``#line`` directives, and maps driver errors back to ``file:line``.

Shaders live in the top-level ``glsl/`` folder (shipped as package data). Mesa and
NVIDIA both accept ``#line LINE SOURCE`` with an integer source id; the loader keeps
the table of ids → file names to translate compile logs.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import moderngl

from ..errors import ShaderCompileError
from . import bindings

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error ..."
_LOG_LOCATION = re.compile(r"(\d+)[:(](\d+)[)(]")


def glsl_root() -> Path:
    """The folder holding the shader files (works from a checkout and an install)."""
    beside = Path(__file__).resolve().parents[2] / "glsl"  # checkout / editable install
    if beside.is_dir():
        return beside
    spec = importlib.util.find_spec("glsl")  # regular install: namespace package data
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("hdJade's glsl/ shader folder is not installed")
    return Path(next(iter(spec.submodule_search_locations)))


@dataclass
class ShaderSource:
    """Preprocessed source plus the file table its ``#line`` ids refer to."""

    text: str
    files: list[str] = field(default_factory=list)

    def locate(self, log: str) -> tuple[str, int | None]:
        m = _LOG_LOCATION.search(log)
        if not m:
            return (self.files[0] if self.files else "?"), None
        file_id, line = int(m.group(1)), int(m.group(2))
        name = self.files[file_id] if file_id < len(self.files) else f"<source {file_id}>"
        return name, line


def preprocess(name: str, defines: dict[str, object] | None = None,
               root: Path | None = None) -> ShaderSource:
    """The program's source: includes expanded (``generated/…`` from the registries), the
    binding table's and then the caller's ``#define``s after ``#version``."""
    root = root or glsl_root()
    out = ShaderSource(text="")
    lines: list[str] = []
    _expand(root, name, lines, out.files, stack=())
    if not lines or not _VERSION.match(lines[0]):
        raise ShaderCompileError(name, 1, "first line must be #version")
    merged = {**bindings.glsl_defines(), **(defines or {})}
    define_lines = [f"#define {k} {_glsl_value(v)}" for k, v in merged.items()]
    out.text = "\n".join([lines[0], *define_lines, "#line 2 0", *lines[1:]]) + "\n"
    return out


def _glsl_value(v: object) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _expand(root: Path, name: str, lines: list[str], files: list[str], stack: tuple):
    if name in stack:
        raise ShaderCompileError(name, None, "recursive #include: " + " → ".join((*stack, name)))
    parsed = generated_source(name) if name.startswith(GENERATED) else _parsed(root / name)
    if parsed is None:
        where = stack[-1] if stack else name
        raise ShaderCompileError(where, None, f"#include file not found: {name}")
    if name not in files:
        files.append(name)
    file_id = files.index(name)
    if stack:
        lines.append(f"#line 1 {file_id}")
    for item in parsed:
        if isinstance(item, str):                 # a run of plain lines, already joined
            lines.append(item)
            continue
        lineno, include, text = item
        if include is not None:
            # include paths are relative to the glsl/ root: #include "include/sh.glsl"
            _expand(root, include, lines, files, stack + (name,))
            lines.append(f"#line {lineno + 1} {file_id}")
        elif stack:
            lines.append(f"#line {lineno + 1} {file_id}")  # only the top file's #version counts
        else:
            lines.append(text)


GENERATED = "generated/"


def generated_source(name: str):
    """A ``generated/…`` include: the text a registry writes (one parsed run of lines), or
    None when no registry writes that name."""
    make = generators().get(name.removeprefix(GENERATED))
    return None if make is None else _parse_text(make())


@functools.lru_cache(maxsize=1)
def generators() -> dict:
    """Name → function of the includes the registries generate."""
    from .. import frame
    from ..lighting import kinds
    from ..translucency import slots, terms
    return {"aov_outputs.glsl": frame.forward_outputs_glsl,
            "aov_resolve_inputs.glsl": frame.resolve_inputs_glsl,
            "aov_resolve.glsl": frame.resolve_outputs_glsl,
            "light_types.glsl": kinds.light_types_glsl,
            "translucency_terms.glsl": terms.terms_glsl,
            "glow_attributes.glsl": slots.glow_attributes_glsl}


def _parsed(path: Path):
    """A shader file as a tuple of items — a string (a run of plain lines joined by
    newlines) or (line number, included name, None) for an ``#include`` or (line number,
    None, text) for a ``#version`` line — or None when there is no such file. Kept per
    process by path and modification time: a program's includes are shared by the others.
    Runs of plain lines are joined once, so expanding a program appends a few strings per
    file instead of one per line (the per-line work of every include of every program
    took ~30 ms of each ``record`` start-up, then ~20 ms)."""
    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:
        return None
    if not os.path.isfile(path):
        return None
    return _parse_file(str(path), stamp)


@functools.lru_cache(maxsize=256)
def _parse_file(path: str, stamp: int) -> tuple:
    return _parse_text(Path(path).read_text())


@functools.lru_cache(maxsize=32)
def _parse_text(text: str) -> tuple:
    items: list = []
    run: list[str] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        m = _INCLUDE.match(line) if "#" in line else None     # no '#': a plain line
        if m is None and not ("#" in line and _VERSION.match(line)):
            run.append(line)
            continue
        if run:
            items.append("\n".join(run))
            run = []
        items.append((lineno, m.group(1), None) if m else (lineno, None, line))
    if run:
        items.append("\n".join(run))
    return tuple(items)


_UNIFORM = re.compile(r"^\s*(?:layout\s*\([^)]*\)\s*)?uniform\s+\w+\s+(\w+)", re.MULTILINE)


@dataclass(frozen=True)
class ProgramInfo:
    """What ``set_uniforms`` checks a name against: the uniforms the program's source
    declares (in any preprocessor branch; the driver keeps only the active ones)."""
    label: str
    declared: frozenset


def declared_uniforms(*sources) -> frozenset:
    return frozenset(m.group(1) for src in sources if src is not None
                     for m in _UNIFORM.finditer(src.text))


class ProgramCache:
    """Compiled programs keyed by (stage files, defines). Owned by the RenderParam; freed
    by ``release()``."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._programs: dict[tuple, object] = {}

    def program(self, vertex: str, fragment: str | None = None,
                defines: dict[str, object] | None = None) -> moderngl.Program:
        key = ("graphics", vertex, fragment, tuple(sorted((defines or {}).items())))
        if key not in self._programs:
            vs = preprocess(vertex, defines)
            fs = preprocess(fragment, defines) if fragment else None
            prog = _compile(lambda: self.ctx.program(
                vertex_shader=vs.text, fragment_shader=fs.text if fs else None), vs, fs)
            prog.extra = ProgramInfo(f"{vertex}+{fragment}", declared_uniforms(vs, fs))
            self._programs[key] = prog
        return self._programs[key]

    def compute(self, name: str, defines: dict[str, object] | None = None) -> moderngl.ComputeShader:
        key = ("compute", name, tuple(sorted((defines or {}).items())))
        if key not in self._programs:
            src = preprocess(name, defines)
            prog = _compile(lambda: self.ctx.compute_shader(src.text), src, None)
            prog.extra = ProgramInfo(name, declared_uniforms(src))
            self._programs[key] = prog
        return self._programs[key]

    def release(self):
        for p in self._programs.values():
            p.release()
        self._programs.clear()


def _compile(build, first: ShaderSource, second: ShaderSource | None):
    try:
        return build()
    except moderngl.Error as e:
        log = str(e)
        # moderngl's message names the failing stage; choose the matching source table
        src = second if (second and "fragment_shader" in log) else first
        path, line = src.locate(log.split("\n", 1)[-1])
        raise ShaderCompileError(path, line, log) from e
