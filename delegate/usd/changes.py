"""Change tracking for the scene delegate: which dirty bits an attribute edit or a time
change sets, and the queue that ``Usd.Notice.ObjectsChanged`` fills.

Varying masks (Hydra's ``ValueMightBeTimeVarying`` trick) are computed once per prim with
:func:`varying_mask` and OR-ed into the prim's bits whenever the time code changes.
"""

from __future__ import annotations

from pxr import Sdf, Tf, Usd, UsdGeom

from ..dirty import Dirty
from .skel import skinning_varying_mask

MESH, CAMERA, LIGHT, MATERIAL = "mesh", "camera", "light", "material"

# Dirty bits after which a drawable's geometry is read again (else only its placement:
# transform, visibility, purpose, material binding).
REREAD = Dirty.POINTS | Dirty.NORMALS | Dirty.TOPOLOGY | Dirty.PRIMVARS | Dirty.PARAMS | Dirty.ADDED
INITIAL = Dirty.ALL & ~Dirty.REMOVED      # first sight of a prim: everything, plus ADDED
RESYNCED = Dirty.ALL & ~(Dirty.ADDED | Dirty.REMOVED)

_MESH_ATTRS = {
    "points": Dirty.POINTS | Dirty.NORMALS,
    "normals": Dirty.NORMALS, "primvars:normals": Dirty.NORMALS,
    "primvars:normals:indices": Dirty.NORMALS,
    "extent": Dirty.CLEAN,
    "velocities": Dirty.POINTS | Dirty.NORMALS, "accelerations": Dirty.POINTS | Dirty.NORMALS,
    "doubleSided": Dirty.PARAMS,
}
_TOPOLOGY_ATTRS = ("faceVertexCounts", "faceVertexIndices", "holeIndices", "orientation",
                   "subdivisionScheme", "radius", "size", "height", "axis", "width", "length")


def is_hierarchical(name: str) -> bool:
    """Attributes whose edit affects every prim below (transform, visibility, purpose)."""
    return name.startswith("xformOp") or name in ("visibility", "purpose")


def attribute_bits(name: str, kind: str) -> Dirty:
    """Dirty bits for an edit of attribute ``name`` on a prim of ``kind``."""
    if name.startswith("xformOp"):
        return Dirty.TRANSFORM
    if name in ("visibility", "purpose"):
        return Dirty.VISIBILITY
    if name.startswith(("material:binding", "collection:")):
        return Dirty.MATERIAL_BINDING
    if kind != MESH:
        return Dirty.PARAMS
    if name in _MESH_ATTRS:
        return _MESH_ATTRS[name]
    if name in _TOPOLOGY_ATTRS:
        return Dirty.TOPOLOGY | Dirty.POINTS | Dirty.NORMALS
    if name.startswith("primvars:"):
        return Dirty.PRIMVARS
    return Dirty.PARAMS


def varying_mask(prim, kind: str) -> Dirty:
    """Bits that may change with the time code: own time-sampled attributes, plus the
    transform and visibility of the prim and every ancestor, and for meshes what their
    skeleton and its animation add (skel.skinning_varying_mask)."""
    mask = skinning_varying_mask(prim) if kind == MESH else Dirty.CLEAN
    for attr in prim.GetAttributes():
        if attr.ValueMightBeTimeVarying():
            mask |= attribute_bits(attr.GetName(), kind)
    ancestor = prim
    while ancestor and not ancestor.IsPseudoRoot():
        xformable = UsdGeom.Xformable(ancestor)
        if xformable and xformable.TransformMightBeTimeVarying():
            mask |= Dirty.TRANSFORM
        vis = ancestor.GetAttribute("visibility")
        if vis and vis.ValueMightBeTimeVarying():
            mask |= Dirty.VISIBILITY
        ancestor = ancestor.GetParent()
    return mask


class NoticeQueue:
    """Collects ``ObjectsChanged`` paths for one stage until the next sync drains them.

    The listener is revoked by :meth:`revoke` (the scene delegate's ``close``)."""

    def __init__(self, stage):
        self.resynced: list[Sdf.Path] = []
        self.changed: list[Sdf.Path] = []
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._on_change, stage)

    def _on_change(self, notice, sender):
        self.resynced.extend(notice.GetResyncedPaths())
        self.changed.extend(notice.GetChangedInfoOnlyPaths())

    def drain(self) -> tuple[list[Sdf.Path], list[Sdf.Path]]:
        out = (self.resynced, self.changed)
        self.resynced, self.changed = [], []
        return out

    def revoke(self):
        if self._listener is not None:
            self._listener.Revoke()
            self._listener = None
