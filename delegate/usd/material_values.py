"""Material input values checked at sync, as bad geometry is (``mesh.py``): through the
scene delegate's :class:`~.diagnostics.Diagnostics`, so a bad value is one warning naming
the shader prim, the input and the value, and says what was drawn instead — under
``strict`` (``hdjade record --strict``) it is a PrimDataError and nothing is written.

What is drawn instead: a non-finite value (NaN, ±inf) takes the input's default; a finite
value outside its range is clamped into it (σ below 0 → 0, a colour channel into [0, 1],
an ior ≤ 0 → the default). Who calls it: ``material.py`` for JadeTranslucent and
UsdPreviewSurface inputs, before any medium or surface is derived from them (so no numpy
warning of a square root of a negative albedo reaches the log).
"""

from __future__ import annotations

import math

from .diagnostics import Diagnostics

UNIT = (0.0, 1.0)            # colours and weights that are fractions
NON_NEGATIVE = (0.0, None)   # coefficients per mm, emission
POSITIVE = (0.0, None)       # with ``open_low``: an index of refraction
# UsdPreviewSurface fields (PreviewSurfaceData names): (bounds, open_low)
PREVIEW_BOUNDS = {"diffuse_color": (UNIT, False), "specular_color": (UNIT, False),
                  "emissive_color": (NON_NEGATIVE, False), "metallic": (UNIT, False),
                  "roughness": (UNIT, False), "opacity": (UNIT, False),
                  "opacity_threshold": (UNIT, False), "ior": (POSITIVE, True)}
# JadeTranslucent inputs: σ per mm ≥ 0, ior > 0, diffuseColor in [0, 1]
JADE_BOUNDS = {"sigmaS": (NON_NEGATIVE, False), "sigmaA": (NON_NEGATIVE, False),
               "ior": (POSITIVE, True), "diffuseColor": (UNIT, False)}


def checked(value, prim_path: str, name: str, diag: Diagnostics | None, default,
            bounds=UNIT, open_low: bool = False):
    """``value`` (a float or a colour) when it is finite and within ``bounds``; else one
    warning (an error under strict) and the default or the clamped value."""
    values = _floats(value)
    low, high = bounds
    if not all(math.isfinite(v) for v in values):
        return _report(diag, prim_path, name, values, "is not finite", default, "the default")
    if open_low and min(values) <= low:
        return _report(diag, prim_path, name, values, f"must be > {low:g}", default,
                       "the default")
    clamped = [min(max(v, low), math.inf if high is None else high) for v in values]
    if clamped == values:
        return value
    span = f"[{low:g}, {'inf' if high is None else f'{high:g}'}]"
    fixed = tuple(clamped) if hasattr(value, "__len__") else clamped[0]
    return _report(diag, prim_path, name, values, f"is outside {span}", fixed, "clamped to")


def _report(diag, prim_path, name, values, reason, fixed, what):
    if diag is not None:
        used = f"the default {_text(_floats(fixed))} used" if what == "the default" \
            else f"clamped to {_text(_floats(fixed))}"
        diag.problem(prim_path, f"inputs:{name}", f"{_text(values)} {reason}",
                     recoverable=True, consequence=used)
    return fixed


def _floats(value) -> list[float]:
    return [float(v) for v in value] if hasattr(value, "__len__") else [float(value)]


def _text(values) -> str:
    return "(" + ", ".join(f"{v:g}" for v in values) + ")" if len(values) > 1 \
        else f"{values[0]:g}"
