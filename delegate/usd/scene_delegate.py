"""The scene delegate: pulls prims from a ``Usd.Stage`` at a time code into a
:class:`~delegate.snapshot.SceneSnapshot`, with Hydra-style dirty bits per prim path.

Who calls it: the renderer, once per frame (``sync``), and ``close`` when done (it revokes
the ``ObjectsChanged`` listener). Prims that are neither time-varying nor edited keep their
previous snapshot objects (``is`` identity) and get no dirty entry.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..dirty import Dirty
from ..settings import RenderSettings
from ..snapshot import MeshData, SceneSnapshot
from .camera import read_camera
from .changes import (CAMERA, INITIAL, LIGHT, MATERIAL, MESH, REREAD, RESYNCED, NoticeQueue,
                      attribute_bits, is_hierarchical, varying_mask)
from .diagnostics import Diagnostics, SkipPrim
from .implicit import IMPLICIT_TYPES, read_implicit_geometry
from ..geometry.subdivide import refine
from .instancing import (POINT_INSTANCER, instancer_drawables, instancer_mesh_matrices,
                         instancer_varying, native_varying, native_world_matrices)
from .light import LIGHT_TYPES, read_light
from .material import bound_material_path, material_might_vary, read_material
from .mesh import read_mesh_geometry
from .skel import SkelDeformers, is_skel_scaffolding
from .stage import stage_units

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
SUBDIVIDED_SCHEMES = ("catmullClark", "loop")   # refined at complexity medium and up


@dataclass
class _Entry:
    kind: str
    varying: Dirty
    bits: Dirty = INITIAL
    data: object | None = None
    warnings: tuple[str, ...] = ()
    instancer: str | None = None     # PointInstancer whose prototypes hold this mesh


class UsdSceneDelegate:
    """Reads meshes, implicit shapes, cameras, lights and their bound materials."""

    def __init__(self, stage: Usd.Stage, settings: RenderSettings, stage_path: str | None = None):
        self.stage = stage
        self.settings = settings
        self.stage_path = stage_path or stage.GetRootLayer().identifier
        self._entries: dict[str, _Entry] = {}
        self._materials: dict[str, _Entry] = {}
        self._unsupported: set[str] = set()
        self._removed: set[str] = set()
        self._time_key = None
        self._prototypes: set[str] = set()      # native prototypes already populated
        self._instancer_cache: dict[str, dict] = {}
        self._notices = NoticeQueue(stage)
        self._skel = SkelDeformers(stage)       # UsdSkel bindings, found lazily
        self._populate(stage.GetPseudoRoot())

    def close(self):
        """Stop listening to stage edits. The delegate must not be synced afterwards."""
        self._notices.revoke()

    # --- sync -----------------------------------------------------------------
    def sync(self, time_code) -> tuple[SceneSnapshot, dict[str, Dirty]]:
        """Snapshot at ``time_code`` (a float, NaN or a Usd.TimeCode for default) and the
        dirty bits per prim path since the previous sync; see the module docstring."""
        time = time_code if isinstance(time_code, Usd.TimeCode) else Usd.TimeCode(time_code)
        key = "default" if time.IsDefault() else time.GetValue()
        self._apply_notices()
        if key != self._time_key:
            for entry in self._entries.values():
                entry.bits |= entry.varying
            for entry in self._materials.values():
                entry.bits |= entry.varying
            self._time_key = key
        mpu, up = stage_units(self.stage)
        self._instancer_cache = {}
        dirty = self._read_dirty(self._entries, time, UsdGeom.XformCache(time), mpu)
        self._update_material_entries()
        dirty.update(self._read_dirty(self._materials, time, None, mpu))
        dirty.update({path: Dirty.REMOVED for path in self._removed})
        self._removed = set()
        return self._snapshot(time, mpu, up), dirty

    def _read_dirty(self, entries, time, xcache, mpu) -> dict[str, Dirty]:
        dirty = {}
        for path, entry in entries.items():
            if not entry.bits:
                continue
            had = entry.data is not None
            bits = self._read(path, entry, time, xcache, mpu)
            entry.bits = Dirty.CLEAN
            has = entry.data is not None
            if had and not has:
                dirty[path] = Dirty.REMOVED
            elif has and bits:
                dirty[path] = bits & ~(Dirty.ADDED | Dirty.REMOVED) | (Dirty.CLEAN if had else Dirty.ADDED)
        return dirty

    def _read(self, path, entry, time, xcache, mpu) -> Dirty:
        """Re-read one entry; returns the bits that really changed (CLEAN: nothing did)."""
        prim = self.stage.GetPrimAtPath(path)
        diag = Diagnostics(self.settings.strict)
        bits = entry.bits
        try:
            if not prim:
                entry.data = None
            elif entry.kind == MATERIAL:
                entry.data = read_material(prim, time, mpu, diag)
            elif entry.kind == MESH and entry.data is not None and not bits & REREAD:
                new = self._replace_placement(prim, entry.data, time, xcache)
                bits = bits if new is not entry.data else Dirty.CLEAN
                entry.data = new
                return bits
            else:
                entry.data = self._read_prim(prim, entry.kind, time, xcache, diag)
        except SkipPrim:
            entry.data = None
        entry.warnings = tuple(diag.warnings)
        return bits

    def _read_prim(self, prim, kind, time, xcache, diag):
        if not self._purpose_ok(prim, kind):
            return None
        if kind == MESH:
            world, instances = self._mesh_transforms(prim, time, xcache)
            if instances is not None and len(instances) == 0:
                return None
        else:
            world = np.array(xcache.GetLocalToWorldTransform(prim)).T
        if kind == CAMERA:
            return read_camera(prim, time, world)
        if not self._visible(prim, time) and kind == LIGHT:
            return None
        if kind == LIGHT:
            return read_light(prim, time, world, diag)
        geometry = SUPPORTED_TYPES[prim.GetTypeName()][1](prim, time, diag,
                                                          **self._skel.reader_args(prim, time))
        if geometry is None:
            return None
        if self.settings.complexity != "low" and prim.GetTypeName() == "Mesh" and \
                UsdGeom.Mesh(prim).GetSubdivisionSchemeAttr().Get(time) in SUBDIVIDED_SCHEMES:
            geometry = refine(geometry, self.settings.complexity)  # uniform Loop, no creases
        return MeshData(str(prim.GetPath()), world_from_object=world,
                        instance_transforms=instances, **self._placement(prim, time), **geometry)

    def _mesh_transforms(self, prim, time, xcache):
        """(world_from_object, instance_transforms or None); instanced meshes get an
        identity world and their full per-instance matrices (see instancing.py)."""
        path = str(prim.GetPath())
        entry = self._entries.get(path)
        if entry is not None and entry.instancer is not None:
            key = entry.instancer
            if key not in self._instancer_cache:
                self._instancer_cache[key] = instancer_mesh_matrices(
                    self.stage.GetPrimAtPath(key), time, xcache, _drawable)
            return np.eye(4), self._instancer_cache[key].get(path, np.zeros((0, 4, 4)))
        if prim.IsInPrototype():
            mats = native_world_matrices(prim, time, xcache)
            return np.eye(4), np.array(mats).reshape(-1, 4, 4)
        return self._skel.world_from_object(prim, time, xcache), None   # skinned: skeleton

    def _placement(self, prim, time) -> dict:
        return {"visible": self._visible(prim, time),
                "purpose": str(UsdGeom.Imageable(prim).ComputePurpose()),
                "material_path": bound_material_path(prim)}

    def _replace_placement(self, prim, old: MeshData, time, xcache) -> MeshData | None:
        """Same arrays, new transform/visibility/binding; ``old`` itself when unchanged."""
        if not self._purpose_ok(prim, MESH):
            return None
        world, instances = self._mesh_transforms(prim, time, xcache)
        if instances is not None and len(instances) == 0:
            return None
        fields = self._placement(prim, time)
        same_instances = (instances is None and old.instance_transforms is None) or (
            instances is not None and old.instance_transforms is not None
            and np.array_equal(instances, old.instance_transforms))
        if np.array_equal(world, old.world_from_object) and same_instances and all(
                getattr(old, k) == v for k, v in fields.items()):
            return old
        return dataclasses.replace(old, world_from_object=world, instance_transforms=instances,
                                   **fields)

    def _visible(self, prim, time) -> bool:
        return UsdGeom.Imageable(prim).ComputeVisibility(time) != UsdGeom.Tokens.invisible

    def _purpose_ok(self, prim, kind) -> bool:
        if kind == CAMERA:
            return True
        return str(UsdGeom.Imageable(prim).ComputePurpose()) in self.settings.purposes

    # --- population and change processing ----------------------------------------
    def _populate(self, root) -> set[str]:
        """Create entries for the supported prims under ``root``; returns their paths."""
        found = set()
        it = iter(Usd.PrimRange(root, TRAVERSAL))
        for prim in it:
            kind = SUPPORTED_TYPES.get(prim.GetTypeName(), (None,))[0]
            path = str(prim.GetPath())
            if prim.IsInstance() and prim.GetPrototype():
                found |= self._populate_prototype(prim.GetPrototype())
            if kind is not None:
                self._entries[path] = _Entry(kind, varying_mask(prim, kind) | native_varying(prim))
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
        return self._populate(prototype)

    def _populate_instancer(self, instancer) -> set[str]:
        """One entry per drawable prim under the instancer's prototypes."""
        found = set()
        varying = instancer_varying(instancer)
        for prim in instancer_drawables(instancer, _drawable):
            kind = SUPPORTED_TYPES[prim.GetTypeName()][0]
            path = str(prim.GetPath())
            self._entries[path] = _Entry(kind, varying_mask(prim, kind) | varying,
                                         instancer=str(instancer.GetPath()))
            found.add(path)
        return found

    def _report_unsupported(self, prim):
        path = str(prim.GetPath())
        if path not in self._unsupported:
            self._unsupported.add(path)
            log.warning("<%s>: prim type %s is not supported; skipped", path, prim.GetTypeName())

    def _apply_notices(self):
        resynced, changed = self._notices.drain()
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
        old = {p: e for p, e in self._entries.items() if Sdf.Path(p).HasPrefix(root)}
        self._prototypes = {p for p in self._prototypes if not Sdf.Path(p).HasPrefix(root)}
        for path in old:
            del self._entries[path]
        prim = self.stage.GetPrimAtPath(root)
        found = self._populate(prim) if prim else set()
        for path in found:
            if path in old:
                self._entries[path].data = old[path].data
                self._entries[path].bits = RESYNCED
        self._removed |= {p for p, e in old.items() if p not in found and e.data is not None}
        self._unsupported = {p for p in self._unsupported if not Sdf.Path(p).HasPrefix(root)}
        for path, entry in self._materials.items():
            if Sdf.Path(path).HasPrefix(root):
                entry.bits |= Dirty.PARAMS

    def _mark_changed(self, path: Sdf.Path):
        prim_path = path.GetPrimPath()
        if path.IsAbsoluteRootPath():           # layer metadata: metersPerUnit, upAxis
            for entry in self._materials.values():
                entry.bits |= Dirty.PARAMS
            return
        name = path.name if path.IsPropertyPath() else ""
        for skinned in self._skel.driven_by(prim_path):      # edited Skeleton / SkelAnimation
            if skinned in self._entries:
                self._entries[skinned].bits |= Dirty.POINTS | Dirty.NORMALS
        for mat_path, entry in self._materials.items():
            if prim_path.HasPrefix(Sdf.Path(mat_path)):
                entry.bits |= Dirty.PARAMS
        self._mark_instanced(prim_path, name)
        if is_hierarchical(name) or name.startswith("material:binding"):
            self._mark_under(prim_path, attribute_bits(name, MESH), None, refresh=True)
        elif name.startswith("collection:"):
            self._mark_under(Sdf.Path.absoluteRootPath, Dirty.MATERIAL_BINDING, MESH)
        elif str(prim_path) in self._entries:
            entry = self._entries[str(prim_path)]
            entry.bits |= attribute_bits(name, entry.kind) if name else Dirty.PARAMS
            entry.varying = varying_mask(self.stage.GetPrimAtPath(prim_path), entry.kind)

    def _mark_instanced(self, prim_path: Sdf.Path, name: str):
        """Edits of an instance prim's placement or of a PointInstancer's attributes move
        instanced meshes whose entries live elsewhere (prototype or prototype-mesh paths)."""
        inst_bits = Dirty.TRANSFORM | Dirty.INSTANCER | Dirty.VISIBILITY
        for path, entry in self._entries.items():
            if entry.instancer == str(prim_path) or (
                    is_hierarchical(name) and (entry.instancer or path.startswith("/__Prototype"))):
                entry.bits |= inst_bits

    def _mark_under(self, root: Sdf.Path, bits: Dirty, kind: str | None, refresh=False):
        for path, entry in self._entries.items():
            if (kind is None or entry.kind == kind) and Sdf.Path(path).HasPrefix(root):
                entry.bits |= bits if entry.kind == MESH or not bits & Dirty.MATERIAL_BINDING \
                    else Dirty.CLEAN
                if refresh:
                    entry.varying = varying_mask(self.stage.GetPrimAtPath(path), entry.kind)

    def _update_material_entries(self):
        """One material entry per material bound to a mesh in the snapshot."""
        bound = {e.data.material_path for e in self._entries.values()
                 if e.kind == MESH and e.data is not None and e.data.material_path}
        for path in bound - self._materials.keys():
            prim = self.stage.GetPrimAtPath(path)
            self._materials[path] = _Entry(
                MATERIAL, Dirty.PARAMS if material_might_vary(prim) else Dirty.CLEAN)
        for path in self._materials.keys() - bound:
            if self._materials.pop(path).data is not None:
                self._removed.add(path)

    def _snapshot(self, time, mpu, up) -> SceneSnapshot:
        by_kind = {MESH: [], CAMERA: [], LIGHT: []}
        for path in sorted(self._entries):
            entry = self._entries[path]
            if entry.data is not None:
                by_kind[entry.kind].append(entry.data)
        warnings = [w for e in (*self._entries.values(), *self._materials.values())
                    for w in e.warnings]
        value = time.GetValue()
        return SceneSnapshot(
            stage_path=self.stage_path, time_code=math.nan if time.IsDefault() else value,
            meters_per_unit=mpu, up_axis=up, meshes=tuple(by_kind[MESH]),
            lights=tuple(by_kind[LIGHT]),
            materials={p: e.data for p, e in sorted(self._materials.items()) if e.data is not None},
            cameras={c.prim_path: c for c in by_kind[CAMERA]}, warnings=tuple(warnings))


def _drawable(prim) -> bool:
    return SUPPORTED_TYPES.get(prim.GetTypeName(), (None,))[0] == MESH


def _outermost(paths: list[Sdf.Path]) -> list[Sdf.Path]:
    """Drop paths that lie under another path of the (sorted) list."""
    out: list[Sdf.Path] = []
    for path in paths:
        if not out or not path.HasPrefix(out[-1]):
            out.append(path)
    return out
