"""Points of a ``UsdGeom.PointBased`` prim at a time code, honouring ``velocities``.

The rule is UsdGeom's (``UsdGeomPointBased::ComputePointsAtTime`` with the base time equal
to the time, as for a frame without motion blur): take the positions sample at or below the
time code (the first sample when the time lies before it); when ``velocities`` has a sample
at that *same* time with the same number of elements, extrapolate

    p(t) = p(s) + v(s)·Δ + ½·a(s)·Δ²,   Δ = (t − s) / timeCodesPerSecond   (seconds)

(``accelerations`` likewise, when aligned). Otherwise the value is the attribute's own
``Get(t)``: USD's linear interpolation between bracketing samples (held when the element
counts differ). Unlike UsdGeom this does not print a warning every frame for misaligned
samples; it simply falls back.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from .primvars import value_kind, vec3_values


def points_at_time(point_based: UsdGeom.PointBased, time) -> np.ndarray:
    """(N,3) float64 points at ``time`` (a float or ``Usd.TimeCode``); (0,3) when unset."""
    time = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(time)
    attr = point_based.GetPointsAttr()
    interpolated = _array(attr.Get(time))
    if time.IsDefault() or attr.GetNumTimeSamples() == 0:
        return interpolated
    sample = _sample_at_or_below(attr, time.GetValue())
    velocities = _aligned(point_based.GetVelocitiesAttr(), sample)
    base = _array(attr.Get(sample))
    if velocities is None or len(velocities) != len(base):
        return interpolated
    stage = point_based.GetPrim().GetStage()
    delta = (time.GetValue() - sample) / stage.GetTimeCodesPerSecond()   # seconds
    points = base + velocities * delta
    accelerations = _aligned(point_based.GetAccelerationsAttr(), sample)
    if accelerations is not None and len(accelerations) == len(base):
        points += 0.5 * accelerations * delta * delta
    return points


def _sample_at_or_below(attr, t: float) -> float:
    """The lower bracketing sample (the first one when ``t`` precedes every sample)."""
    lower, _upper = attr.GetBracketingTimeSamples(t)
    return lower


def _aligned(attr, sample: float) -> np.ndarray | None:
    """The attribute's value at ``sample`` when it has a time sample exactly there."""
    if not attr or not attr.HasAuthoredValue() or sample not in attr.GetTimeSamples():
        return None
    return _array(attr.Get(sample))


class PointsTypeError(ValueError):
    """``points`` holds something other than an array of 3-vectors (int, double[]...)."""


def _array(value) -> np.ndarray:
    if value is None or (hasattr(value, "__len__") and len(value) == 0):
        return np.zeros((0, 3))
    arr = vec3_values(value)
    if arr is None:
        raise PointsTypeError(f"authored as {value_kind(value)}, expected point3f[]")
    return arr
