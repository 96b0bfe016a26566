"""Confine submitted paths to the configured input and output roots.

A relative path is taken relative to the first root; every path is resolved with
``os.path.realpath`` (so ``..`` and symlinks cannot escape) before the containment test.
What a render opens afterwards — layers, assets, MaterialX documents and their files — is
checked by the same rule in the render server (``delegate.usd.inputs.InputPolicy``, given
the job's roots).
"""

from __future__ import annotations

import os

from .errors import JobSpecError, PathNotAllowed


def confine(kind: str, path: str, roots: tuple[str, ...]) -> str:
    """Absolute real path of ``path`` if it lies inside one of ``roots``; else PathNotAllowed
    naming the path as given."""
    if not isinstance(path, str) or not path or "\x00" in path:
        raise JobSpecError(f"{kind} path {path!r} is empty or invalid")
    base = roots[0] if roots else os.getcwd()
    candidate = path if os.path.isabs(path) else os.path.join(base, path)
    real = os.path.realpath(os.path.expanduser(candidate))
    for root in roots:
        if real == root or real.startswith(root.rstrip(os.sep) + os.sep):
            return real
    raise PathNotAllowed(kind, path, roots)


def confine_input(path: str, roots: tuple[str, ...]) -> str:
    """The real path of a submitted stage or session layer: inside the roots and a regular
    file (a FIFO or a device is refused by ``os.stat``, never opened)."""
    from delegate.io.file_kind import special_file
    real = confine("input", path, roots)
    what = special_file(real)
    if what is not None:
        raise JobSpecError(f"input path {path!r} is {what}, not a regular file")
    if not os.path.isfile(real):
        raise JobSpecError(f"input path {path!r}: no such file")
    return real


def confine_output_pattern(pattern: str, roots: tuple[str, ...]) -> str:
    """Resolve the folder of an output pattern (placeholders live in the file name)."""
    folder, name = os.path.split(pattern)
    if not name:
        raise JobSpecError(f"output pattern {pattern!r} has no file name")
    try:
        real_folder = confine("output", folder or ".", roots)
    except PathNotAllowed:
        raise PathNotAllowed("output", pattern, roots) from None
    if "#" in real_folder:
        raise JobSpecError(f"output pattern {pattern!r}: frame placeholders belong in the file "
                           f"name, not the folder")
    return os.path.join(real_folder, name)


def inside(path: str, roots) -> bool:
    real = os.path.realpath(path)
    return any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in roots)
