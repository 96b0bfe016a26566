"""The scene delegate's prim table: which prims of a stage it reads, and the dirty bits
that stage edits give them.

Population walks the stage (``TRAVERSAL``: instance proxies are not visited, each native
prototype is populated once; PointInstancer prototypes become entries of the instancer;
an unsupported boundable type is logged once with its path). Change processing turns the
``Usd.Notice.ObjectsChanged`` paths queued since the last sync into dirty bits: resyncs
re-populate the subtree (entries that survive keep their data), info-only edits OR the
attribute's bits (changes.py) into the entries they affect.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from pxr import Sdf, Usd, UsdGeom

from ..dirty import Dirty
from .changes import (
    CAMERA,
    INITIAL,
    LIGHT,
    MATERIAL,
    MESH,
    RESYNCED,
    NoticeQueue,
    attribute_bits,
    is_hierarchical,
    varying_mask,
)
from .implicit import IMPLICIT_TYPES, read_implicit_geometry
from .instancing import (
    POINT_INSTANCER,
    instancer_drawables,
    instancer_varying,
    native_varying,
)
from .light import LIGHT_TYPES
from .material import material_might_vary
from .mesh import TopologyCache, read_mesh_geometry
from .skel import is_skel_scaffolding

log = logging.getLogger("hdjade.usd")

# The one table of supported prim types: type name → (kind, geometry reader or None).
SUPPORTED_TYPES = {
    "Mesh": (MESH, read_mesh_geometry),
    **{t: (MESH, read_implicit_geometry) for t in IMPLICIT_TYPES},
    "Camera": (CAMERA, None),
    **{t: (LIGHT, None) for t in LIGHT_TYPES},
}
# active, loaded, defined; instance proxies are not visited: each prototype is read once
# and drawn instanced (delegate/usd/instancing.py)
TRAVERSAL = Usd.PrimDefaultPredicate


@dataclass
class Entry:
    """One read prim: its kind, varying mask, pending bits and last snapshot data."""
    kind: str
    varying: Dirty
    bits: Dirty = INITIAL
    data: object | None = None
    warnings: tuple[str, ...] = ()
    instancer: str | None = None     # PointInstancer whose prototypes hold this mesh
    drawn: tuple = ()                # meshes: data split by materialBind subsets ...
    drawn_of: object | None = None   # ... of this data object
    topology: TopologyCache = field(default_factory=TopologyCache)  # meshes: reused plan


class PrimTable:
    """Entries by prim path (drawables, cameras, lights) and by material path.

    Who calls it: :class:`~delegate.usd.scene_delegate.UsdSceneDelegate` builds one per
    stage, calls :meth:`apply_notices` at the start of each sync, reads and clears the
    entries' bits, calls :meth:`update_material_entries` once the meshes are read and
    :meth:`take_removed` for the REMOVED dirty entries; :meth:`close` revokes the
    ``ObjectsChanged`` listener (the table owns no other resource)."""

    def __init__(self, stage, skel):
        self.stage = stage
        self.entries: dict[str, Entry] = {}
        self.materials: dict[str, Entry] = {}
        self.removed: set[str] = set()
        self.notices = NoticeQueue(stage)
        self._skel = skel                      # UsdSkel bindings, invalidated on resync
        self._unsupported: set[str] = set()
        self._prototypes: set[str] = set()     # native prototypes already populated
        self.populate(stage.GetPseudoRoot())

    def close(self):
        self.notices.revoke()

    def take_removed(self) -> set[str]:
        """Paths whose data left the snapshot since the previous call."""
        removed, self.removed = self.removed, set()
        return removed

    # --- population ---------------------------------------------------------------
    def populate(self, root) -> set[str]:
        """Create entries for the supported prims under ``root``; returns their paths."""
        found = set()
        it = iter(Usd.PrimRange(root, TRAVERSAL))
        for prim in it:
            kind = SUPPORTED_TYPES.get(prim.GetTypeName(), (None,))[0]
            path = str(prim.GetPath())
            if prim.IsInstance() and prim.GetPrototype():
                found |= self._populate_prototype(prim.GetPrototype())
            if kind is not None:
                self.entries[path] = Entry(kind, varying_mask(prim, kind) | native_varying(prim))
                found.add(path)
            elif prim.GetTypeName() == POINT_INSTANCER:
                found |= self._populate_instancer(prim)
                it.PruneChildren()
            elif prim.IsA(UsdGeom.Boundable) and not is_skel_scaffolding(prim):
                self._report_unsupported(prim)
                it.PruneChildren()
        return found

    def _populate_prototype(self, prototype) -> set[str]:
        """Entries for a native prototype's prims, once per sync of its subtree."""
        path = str(prototype.GetPath())
        if path in self._prototypes:
            return set()
        self._prototypes.add(path)
        return self.populate(prototype)

    def _populate_instancer(self, instancer) -> set[str]:
        """One entry per drawable prim under the instancer's prototypes."""
        found = set()
        varying = instancer_varying(instancer)
        for prim in instancer_drawables(instancer, drawable):
            kind = SUPPORTED_TYPES[prim.GetTypeName()][0]
            path = str(prim.GetPath())
            self.entries[path] = Entry(kind, varying_mask(prim, kind) | varying,
                                       instancer=str(instancer.GetPath()))
            found.add(path)
        return found

    def _report_unsupported(self, prim):
        path = str(prim.GetPath())
        if path not in self._unsupported:
            self._unsupported.add(path)
            log.warning("<%s>: prim type %s is not supported; skipped", path, prim.GetTypeName())

    # --- change processing ----------------------------------------------------------
    def apply_notices(self):
        """Turn the ObjectsChanged paths queued since the last call into entry bits."""
        resynced, changed = self.notices.drain()
        prims = sorted({p.GetPrimPath() for p in resynced
                        if p.IsPrimPath() or p.IsAbsoluteRootPath()})
        for path in _outermost(prims):
            self._resync(path)
        for path in [p for p in resynced if p.IsPropertyPath()] + changed:
            self._mark_changed(path)
        if prims:                      # bindings may have moved with any recomposition
            self._mark_under(Sdf.Path.absoluteRootPath, Dirty.MATERIAL_BINDING, MESH)

    def _resync(self, root: Sdf.Path):
        self._skel.invalidate()
        old = {p: e for p, e in self.entries.items() if Sdf.Path(p).HasPrefix(root)}
        self._prototypes = {p for p in self._prototypes if not Sdf.Path(p).HasPrefix(root)}
        for path in old:
            del self.entries[path]
        prim = self.stage.GetPrimAtPath(root)
        found = self.populate(prim) if prim else set()
        for path in found:
            if path in old:
                self.entries[path].data = old[path].data
                self.entries[path].bits = RESYNCED
        self.removed |= {p for p, e in old.items() if p not in found and e.data is not None}
        self._unsupported = {p for p in self._unsupported if not Sdf.Path(p).HasPrefix(root)}
        for path, entry in self.materials.items():
            if Sdf.Path(path).HasPrefix(root):
                entry.bits |= Dirty.PARAMS

    def _mark_changed(self, path: Sdf.Path):
        prim_path = path.GetPrimPath()
        if path.IsAbsoluteRootPath():           # layer metadata: metersPerUnit, upAxis
            for entry in self.materials.values():
                entry.bits |= Dirty.PARAMS
            return
        name = path.name if path.IsPropertyPath() else ""
        for skinned in self._skel.driven_by(prim_path):      # edited Skeleton / SkelAnimation
            if skinned in self.entries:
                self.entries[skinned].bits |= Dirty.POINTS | Dirty.NORMALS
        for mat_path, entry in self.materials.items():
            if prim_path.HasPrefix(Sdf.Path(mat_path)):
                entry.bits |= Dirty.PARAMS
        self._mark_instanced(prim_path, name)
        parent = str(prim_path.GetParentPath())
        if parent in self.entries and self.stage.GetPrimAtPath(prim_path).IsA(UsdGeom.Subset):
            self.entries[parent].bits |= Dirty.MATERIAL_BINDING   # geom_subsets.py
        if is_hierarchical(name) or name.startswith("material:binding"):
            self._mark_under(prim_path, attribute_bits(name, MESH), None, refresh=True)
        elif name.startswith("collection:"):
            self._mark_under(Sdf.Path.absoluteRootPath, Dirty.MATERIAL_BINDING, MESH)
        elif str(prim_path) in self.entries:
            entry = self.entries[str(prim_path)]
            entry.bits |= attribute_bits(name, entry.kind) if name else Dirty.PARAMS
            entry.varying = varying_mask(self.stage.GetPrimAtPath(prim_path), entry.kind)

    def _mark_instanced(self, prim_path: Sdf.Path, name: str):
        """Edits of an instance prim's placement or of a PointInstancer's attributes move
        instanced meshes whose entries live elsewhere (prototype or prototype-mesh paths)."""
        inst_bits = Dirty.TRANSFORM | Dirty.INSTANCER | Dirty.VISIBILITY
        looks = name.startswith(("material:binding", "primvars:displayColor"))
        for path, entry in self.entries.items():
            if entry.instancer == str(prim_path) or (
                    is_hierarchical(name) and (entry.instancer or path.startswith("/__Prototype"))):
                entry.bits |= inst_bits
            elif looks and path.startswith("/__Prototype"):     # instance_looks.py
                entry.bits |= Dirty.MATERIAL_BINDING

    def _mark_under(self, root: Sdf.Path, bits: Dirty, kind: str | None, refresh=False):
        for path, entry in self.entries.items():
            if (kind is None or entry.kind == kind) and Sdf.Path(path).HasPrefix(root):
                entry.bits |= bits if entry.kind == MESH or not bits & Dirty.MATERIAL_BINDING \
                    else Dirty.CLEAN
                if refresh:
                    entry.varying = varying_mask(self.stage.GetPrimAtPath(path), entry.kind)

    def update_material_entries(self):
        """One material entry per material bound to a mesh in the snapshot."""
        meshes = [e.data for e in self.entries.values() if e.kind == MESH and e.data is not None]
        bound = {path for mesh in meshes for path in (
            mesh.material_path, *(s.material_path for s in mesh.material_subsets),
            *(mesh.instance_materials or ())) if path}
        for path in bound - self.materials.keys():
            prim = self.stage.GetPrimAtPath(path)
            self.materials[path] = Entry(
                MATERIAL, Dirty.PARAMS if material_might_vary(prim) else Dirty.CLEAN)
        for path in self.materials.keys() - bound:
            if self.materials.pop(path).data is not None:
                self.removed.add(path)


def drawable(prim) -> bool:
    """True for the prim types read as meshes (what instancers' prototypes draw)."""
    return SUPPORTED_TYPES.get(prim.GetTypeName(), (None,))[0] == MESH


def _outermost(paths: list[Sdf.Path]) -> list[Sdf.Path]:
    """Drop paths that lie under another path of the (sorted) list."""
    out: list[Sdf.Path] = []
    for path in paths:
        if not out or not path.HasPrefix(out[-1]):
            out.append(path)
    return out
