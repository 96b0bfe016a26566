"""Whether a prim's vertices can carry its glow (GL-free; the plan's vertex tier and the
vertex gather both ask it), and the shape facts the gather's bounce needs.

The glow varies over the diffusion length; on a mesh whose edges are much shorter than
that, gathering it once per vertex and interpolating loses nothing visible. A prim
qualifies when it has one instance, it is closed (not double-sided), has no normal map,
and its mean edge is at most VERTEX_EDGE_FRACTION of the shortest glow length, 1/σ_tr of
its clearest channel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.measure import is_convex, mean_edge

VERTEX_EDGE_FRACTION = 0.5    # mean edge ≤ this × 1/σ_tr,min (world units)


def dense_enough(edge: float, sigma_s, sigma_a) -> bool:
    """Whether a mesh of mean edge ``edge`` resolves the glow of this medium (σ per world
    unit): edge ≤ VERTEX_EDGE_FRACTION / σ_tr of the clearest channel."""
    s, a = np.asarray(sigma_s, float), np.asarray(sigma_a, float)
    tr = np.sqrt(3.0 * a * (s + a))
    tr_min = float(np.min(tr))
    return tr_min <= 0.0 or edge * tr_min <= VERTEX_EDGE_FRACTION


@dataclass
class _Shape:
    versions: tuple
    edge: float                  # mean edge, world units
    convex: bool | None = None   # measured when asked (a lone prim's glow bounce)
    qualifies: tuple | None = None  # (the MaterialData it was decided for, the answer)


class VertexRule:
    """Per prim, cached with its geometry and placement versions. Owned by the Renderer,
    handed to the planner and the vertex gather."""

    def __init__(self):
        self._shapes: dict[str, _Shape] = {}

    def qualifies(self, g, material) -> bool:
        shape = self._shape(g)
        if shape.qualifies is not None and shape.qualifies[0] is material:
            return shape.qualifies[1]
        d, trans, surf = g.data, material.translucent, material.surface
        ok = not (trans is None or d.instance_count != 1 or d.double_sided
                  or (surf is not None and surf.texture("normal") is not None)) and \
            dense_enough(shape.edge, trans.sigma_s_scene, trans.sigma_a_scene)
        shape.qualifies = (material, ok)
        return ok

    def convex(self, g) -> bool:
        """Whether the prim is convex: then no part of it faces another and, alone, its
        glow has nothing to bounce to."""
        shape = self._shape(g)
        if shape.convex is None:
            shape.convex = is_convex(g.data.points, g.data.indices)
        return shape.convex

    def forget(self, keep):
        """Drop the prims not in ``keep`` (paths)."""
        self._shapes = {p: v for p, v in self._shapes.items() if p in keep}

    def _shape(self, g) -> _Shape:
        versions = (g.geometry_version, g.transform_version)
        shape = self._shapes.get(g.prim_path)
        if shape is None or shape.versions != versions:
            shape = self._shapes[g.prim_path] = _Shape(versions, mean_edge(
                g.data.points, g.data.indices, g.first_instance_world()))
        return shape
