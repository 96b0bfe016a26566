"""A light's Mitsuba emitter: the checks every light shares, then its entry's builder."""

from __future__ import annotations

from ..errors import ExportError
from ..snapshot import LightData
from .kinds import kind_of


def export_light(light: LightData, sun_angle: float = 0.0,
                 images: dict | None = None) -> dict:
    """The Mitsuba emitter (or emitting shape) of one light. A textured dome's image is
    added to ``images`` under the name its ``<image:NAME>`` placeholder gives."""
    if not light.shadow:
        raise ExportError(f"<{light.prim_path}>.inputs:shadow:enable: a light that casts no "
                          "shadow is not exported")
    if light.diffuse != 1.0:
        raise ExportError(f"<{light.prim_path}>.inputs:diffuse = {light.diffuse}: only 1 is "
                          "exported")
    build = kind_of(light).mitsuba
    if build is None:
        raise ExportError(f"<{light.prim_path}>: {kind_of(light).light_type} lights are not "
                          "exported")
    return build(light, sun_angle, images)
