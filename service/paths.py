"""Confine job paths to the configured input and output roots.

A relative path is taken relative to the first root; every path is resolved with
``os.path.realpath`` (so ``..`` and symlinks cannot escape) before the containment test.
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
    real = confine("input", path, roots)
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


# --- everything a stage reads (render server, before the first frame) ------------------
def inside(path: str, roots) -> bool:
    real = os.path.realpath(path)
    return any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in roots)


def confine_layers(usd_path: str, session_layer: str | None, roots) -> list:
    """Before USD composes the stage: open the root and session layers and, breadth first,
    every layer their sublayers, references and payloads name — each resolved path checked
    against ``roots`` *before* it is opened, so a layer outside is never read. Returns the
    opened layers: hold them while the stage opens (it finds them in the layer registry)."""
    from pxr import Sdf, Tf

    held, todo, seen = [], [(p, None) for p in (usd_path, session_layer) if p], set()
    while todo:
        identifier, referrer = todo.pop(0)
        if identifier in seen:
            continue
        seen.add(identifier)
        _check_input(identifier, referrer, "layer", roots)
        try:
            layer = Sdf.Layer.FindOrOpen(identifier)
        except Tf.ErrorException:
            layer = None
        if layer is None:
            continue  # missing or broken: the stage open reports it, naming the file
        held.append(layer)
        for dependency in layer.GetCompositionAssetDependencies():
            resolved = _resolve(layer, dependency)
            if resolved:
                todo.append((resolved, layer.realPath or layer.identifier))
    return held


def confine_assets(stage, roots) -> None:
    """After the stage is open, before anything is drawn: every layer it uses (variable
    expressions and variants included) and every asset its layers name — textures, clips,
    other asset-valued attributes (``UsdUtils.ComputeAllDependencies``)."""
    from pxr import Sdf, UsdUtils

    for layer in stage.GetUsedLayers():
        if not layer.anonymous:
            _check_input(layer.realPath or layer.identifier, None, "layer", roots)
    tops = [stage.GetRootLayer(), stage.GetSessionLayer()]
    for top in (t for t in tops if t is not None and not t.anonymous):
        layers, assets, _unresolved = UsdUtils.ComputeAllDependencies(
            Sdf.AssetPath(top.identifier))
        for layer in layers:
            _check_input(layer.realPath or layer.identifier, top.realPath, "layer", roots)
        for asset in assets:
            _check_input(asset, top.realPath, "asset", roots)


def _resolve(layer, asset_path: str) -> str:
    from pxr import Ar, Sdf

    path, _args = Sdf.Layer.SplitIdentifier(asset_path)
    anchored = Sdf.ComputeAssetPathRelativeToLayer(layer, path) if path else ""
    return str(Ar.GetResolver().Resolve(anchored)) if anchored else ""


def _check_input(path: str, referrer: str | None, kind: str, roots) -> None:
    from pxr import Ar

    outer = Ar.SplitPackageRelativePathOuter(path)[0] if "[" in path else path
    if outer and not inside(outer, roots):
        via = f" (named by {referrer})" if referrer else ""
        raise JobSpecError(f"input {kind} {path!r}{via} is outside the allowed roots "
                           f"({', '.join(roots)})")
