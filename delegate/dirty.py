"""Hydra-style dirty bits, per prim. The scene delegate ORs a prim's *varying mask*
into its bits at each new time code, and ``Usd.Notice.ObjectsChanged`` adds bits for
edited prims; GPU prims re-upload only what their bits name."""

from __future__ import annotations

from enum import IntFlag


class Dirty(IntFlag):
    CLEAN = 0
    POINTS = 1 << 0
    NORMALS = 1 << 1
    TOPOLOGY = 1 << 2
    TRANSFORM = 1 << 3
    VISIBILITY = 1 << 4
    PRIMVARS = 1 << 5        # displayColor/opacity/uv
    MATERIAL_BINDING = 1 << 6
    PARAMS = 1 << 7          # camera / light / material parameters
    INSTANCER = 1 << 8
    ADDED = 1 << 9
    REMOVED = 1 << 10
    ALL = (1 << 11) - 1

    @property
    def geometry(self) -> bool:
        return bool(self & (Dirty.POINTS | Dirty.NORMALS | Dirty.TOPOLOGY | Dirty.PRIMVARS))
