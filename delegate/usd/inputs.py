"""What a render may open: regular files only, and, when roots are given, only files
inside them — checked *before* anything opens the file. :meth:`InputPolicy.open_layers`
walks the layers a stage will compose before USD does; :meth:`InputPolicy.check_stage`
checks every layer and asset the stage uses before the first frame.
Who uses it, and the walk: docs/design.md § delegate/usd/inputs.py.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..errors import InputRefused
from ..io.file_kind import special_file


def inside(path: str, roots) -> bool:
    real = os.path.realpath(path)
    return any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in roots)


@dataclass(frozen=True)
class InputPolicy:
    """``roots``: real paths of the allowed input folders; empty: anywhere (special files
    are refused either way)."""

    roots: tuple[str, ...] = ()

    def check(self, path: str, kind: str, referrer: str | None = None) -> str:
        """``path`` when it may be opened, else InputRefused naming it and ``referrer``."""
        outer = _outer(path)
        if not outer:
            return path
        if self.roots and not inside(outer, self.roots):
            raise InputRefused(kind, path, referrer,
                               f"is outside the allowed roots ({', '.join(self.roots)})")
        what = special_file(outer)
        if what is not None:
            raise InputRefused(kind, path, referrer, f"is {what}, not a regular file; "
                               "refused before it was opened")
        return path

    def open_layers(self, usd_path: str, session_layer: str | None = None) -> list:
        """Open, checked first, every layer the stage will compose; see the module doc."""
        from .layer_walk import walk_layers
        return walk_layers(self, usd_path, session_layer)

    def check_stage(self, stage) -> None:
        """After the stage opened, before anything is drawn: its used layers (variants
        included) and every asset its layers name."""
        from pxr import Sdf, UsdUtils

        for layer in stage.GetUsedLayers():
            if not layer.anonymous:
                self.check(layer.realPath or layer.identifier, "layer")
        tops = [stage.GetRootLayer(), stage.GetSessionLayer()]
        for top in (t for t in tops if t is not None and not t.anonymous):
            layers, assets, _unresolved = UsdUtils.ComputeAllDependencies(
                Sdf.AssetPath(top.identifier))
            for layer in layers:
                self.check(layer.realPath or layer.identifier, "layer", top.realPath)
            for asset in assets:
                self.check(asset, "asset", top.realPath)


ANYWHERE = InputPolicy()   # no roots: only special files are refused


def _outer(path: str) -> str:
    """The file of a package-relative path (``a.usdz[tex.png]`` → ``a.usdz``)."""
    if "[" in path and path.endswith("]"):
        from pxr import Ar
        return Ar.SplitPackageRelativePathOuter(path)[0]
    return path
