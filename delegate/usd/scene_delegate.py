"""The scene delegate: pulls prims from a ``Usd.Stage`` at a time code into a
:class:`~delegate.snapshot.SceneSnapshot`, with Hydra-style dirty bits per prim path.

Who calls it: the renderer, once per frame (``sync``), and ``close`` when done (it revokes
the ``ObjectsChanged`` listener). Prims that are neither time-varying nor edited keep their
previous snapshot objects (``is`` identity) and get no dirty entry.

Which prims are read, and the bits stage edits give them, is the prim table's job
(prim_table.py); this module reads the dirty entries (one reader per prim type), checks
their world transforms (transforms.py) and assembles the snapshot, meshes split by their
materialBind GeomSubsets (geom_subsets.py; each subset's path gets the mesh's bits).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pxr import Usd, UsdGeom

from ..dirty import Dirty
from ..geometry.subdivide import refine
from ..settings import RenderSettings
from ..snapshot import MeshData, SceneSnapshot
from .camera import read_camera
from .changes import CAMERA, LIGHT, MATERIAL, MESH, REREAD
from .diagnostics import Diagnostics, SkipPrim
from .geom_subsets import read_material_subsets, split_material_subsets
from .instance_looks import instance_looks, same_looks, split_instance_looks
from .instancing import instancer_mesh_matrices, native_world_matrices
from .light import read_light
from .material import bound_material_path, read_material_path
from .prim_table import SUPPORTED_TYPES, TRAVERSAL, PrimTable, drawable  # noqa: F401
from .skel import SkelDeformers
from .stage import stage_units
from .transforms import check_instances, check_world

SUBDIVIDED_SCHEMES = ("catmullClark", "loop")   # refined at complexity medium and up
# bits after which a mesh's topology plan (mesh.TopologyCache) is not reused
TOPOLOGY_BITS = REREAD & ~(Dirty.POINTS | Dirty.NORMALS)
# bits after which a prototype mesh's per-instance looks are read again (instance_looks.py)
LOOK_BITS = Dirty.MATERIAL_BINDING | Dirty.VISIBILITY | Dirty.PRIMVARS | Dirty.ADDED


class UsdSceneDelegate:
    """Reads meshes, implicit shapes, cameras, lights and their bound materials."""

    def __init__(self, stage: Usd.Stage, settings: RenderSettings, stage_path: str | None = None,
                 inputs=None):
        """``inputs``: the InputPolicy that files the readers open (.mtlx documents, their
        includes and textures) are checked by; None: special files are refused."""
        self.stage = stage
        self.settings = settings
        self.inputs = inputs
        self.stage_path = stage_path or stage.GetRootLayer().identifier
        self._time_key = None
        self._instancer_cache: dict[str, dict] = {}
        self._skel = SkelDeformers(stage)       # UsdSkel bindings, found lazily
        self._table = PrimTable(stage, self._skel)
        self._entries = self._table.entries     # the table's dicts, shared
        self._materials = self._table.materials
        self._notices = self._table.notices

    def close(self):
        """Stop listening to stage edits. The delegate must not be synced afterwards."""
        self._table.close()

    # --- sync -----------------------------------------------------------------
    def sync(self, time_code) -> tuple[SceneSnapshot, dict[str, Dirty]]:
        """Snapshot at ``time_code`` (a float, NaN or a Usd.TimeCode for default) and the
        dirty bits per prim path since the previous sync; see the module docstring."""
        time = time_code if isinstance(time_code, Usd.TimeCode) else Usd.TimeCode(time_code)
        key = "default" if time.IsDefault() else time.GetValue()
        self._table.apply_notices()
        if key != self._time_key:
            for entry in self._entries.values():
                entry.bits |= entry.varying
            for entry in self._materials.values():
                entry.bits |= entry.varying
            self._time_key = key
        mpu, up = stage_units(self.stage)
        self._instancer_cache = {}
        dirty = self._read_dirty(self._entries, time, UsdGeom.XformCache(time), mpu)
        self._table.update_material_entries()
        dirty.update(self._read_dirty(self._materials, time, None, mpu))
        dirty.update({path: Dirty.REMOVED for path in self._table.take_removed()})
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
                if entry.kind == MESH:
                    for part in _drawn_meshes(entry):        # subsets, instance looks
                        dirty[part.prim_path] = dirty[path]
        return dirty

    def _read(self, path, entry, time, xcache, mpu) -> Dirty:
        """Re-read one entry; returns the bits that really changed (CLEAN: nothing did)."""
        prim = self.stage.GetPrimAtPath(path)
        diag = Diagnostics(self.settings.strict)
        bits = entry.bits
        try:
            if entry.kind == MATERIAL:          # a prim, or a material in a .mtlx document
                entry.data = read_material_path(self.stage, path, time, mpu, diag,
                                                self.inputs)
            elif not prim:
                entry.data = None
            elif entry.kind == MESH and entry.data is not None and not bits & REREAD:
                new = self._replace_placement(prim, entry.data, time, xcache, diag, bits)
                bits = bits if new is not entry.data else Dirty.CLEAN
                if new is not None and not same_looks(entry.data, {
                        "instance_colors": new.instance_colors,
                        "instance_materials": new.instance_materials}):
                    bits |= Dirty.INSTANCER             # instance colours: re-upload
                entry.data = new
                entry.warnings = tuple(diag.warnings) or entry.warnings
                return bits
            else:
                if entry.data is None or bits & TOPOLOGY_BITS:
                    entry.topology.invalidate()     # only points/normals may be re-read
                entry.data = self._read_prim(prim, entry.kind, time, xcache, diag, entry.topology)
        except SkipPrim:
            entry.data = None
            entry.topology.invalidate()
        entry.warnings = tuple(diag.warnings)
        return bits

    def mesh_read_counts(self, path: str) -> dict[str, int]:
        """Full ("topology") and points-only ("points") reads of a mesh so far."""
        entry = self._entries.get(path)
        return dict(entry.topology.reads) if entry is not None else {}

    def _read_prim(self, prim, kind, time, xcache, diag, topology=None):
        if not self._purpose_ok(prim, kind):
            return None
        if kind == MESH:
            world, instances = self._mesh_transforms(prim, time, xcache, diag)
            if instances is not None and len(instances) == 0:
                return None
        else:
            world = np.array(xcache.GetLocalToWorldTransform(prim)).T
            check_world(str(prim.GetPath()), world, diag)
        if kind == CAMERA:
            return read_camera(prim, time, world)
        if not self._visible(prim, time) and kind == LIGHT:
            return None
        if kind == LIGHT:
            return read_light(prim, time, world, diag)
        kwargs = self._skel.reader_args(prim, time)
        if prim.GetTypeName() == "Mesh" and topology is not None:
            kwargs["cache"] = topology
        geometry = SUPPORTED_TYPES[prim.GetTypeName()][1](prim, time, diag, **kwargs)
        if geometry is None:
            return None
        if self.settings.complexity != "low" and prim.GetTypeName() == "Mesh" and \
                UsdGeom.Mesh(prim).GetSubdivisionSchemeAttr().Get(time) in SUBDIVIDED_SCHEMES:
            geometry = refine(geometry, self.settings.complexity)  # uniform Loop, no creases
        return MeshData(str(prim.GetPath()), world_from_object=world,
                        instance_transforms=instances, **self._placement(prim, time), **geometry)

    def _mesh_transforms(self, prim, time, xcache, diag):
        """(world_from_object, instance_transforms or None), degenerate ones reported
        (transforms.py). Instanced meshes get an identity world and their full
        per-instance matrices (see instancing.py)."""
        path = str(prim.GetPath())
        world, instances = self._authored_transforms(prim, time, xcache)
        if instances is None:
            check_world(path, world, diag)
            return world, None
        return world, check_instances(path, world, instances, diag)

    def _authored_transforms(self, prim, time, xcache):
        path = str(prim.GetPath())
        entry = self._entries.get(path)
        if entry is not None and entry.instancer is not None:
            key = entry.instancer
            if key not in self._instancer_cache:
                self._instancer_cache[key] = instancer_mesh_matrices(
                    self.stage.GetPrimAtPath(key), time, xcache, drawable)
            return np.eye(4), self._instancer_cache[key].get(path, np.zeros((0, 4, 4)))
        if prim.IsInPrototype():
            mats = native_world_matrices(prim, time, xcache)
            return np.eye(4), np.array(mats).reshape(-1, 4, 4)
        return self._skel.world_from_object(prim, time, xcache), None   # skinned: skeleton

    def _placement(self, prim, time, looks=None) -> dict:
        """Visibility, purpose, bindings and (prototype meshes) per-instance looks;
        ``looks`` given: those, kept from the previous read."""
        subsets = read_material_subsets(prim, time, self.inputs) \
            if prim.GetTypeName() == "Mesh" else ()
        if looks is None:
            looks = instance_looks(prim, time, self.inputs) if prim.IsInPrototype() else \
                {"instance_materials": None, "instance_colors": None}
        return {"visible": self._visible(prim, time),
                "purpose": str(UsdGeom.Imageable(prim).ComputePurpose()),
                "material_path": bound_material_path(prim, self.inputs),
                "material_subsets": subsets, **looks}

    def _replace_placement(self, prim, old: MeshData, time, xcache, diag,
                           bits=Dirty.ALL) -> MeshData | None:
        """Same arrays, new transform/visibility/binding; ``old`` itself when unchanged.
        Per-instance looks are re-read only when bindings, primvars or visibility may have
        changed (moving instances keep theirs: ~0.2 s per 1,000 instances)."""
        if not self._purpose_ok(prim, MESH):
            return None
        world, instances = self._mesh_transforms(prim, time, xcache, diag)
        if instances is not None and len(instances) == 0:
            return None
        keep = not bits & LOOK_BITS and old.instance_transforms is not None and \
            instances is not None and len(instances) == len(old.instance_transforms)
        fields = self._placement(prim, time, {"instance_materials": old.instance_materials,
                                              "instance_colors": old.instance_colors}
                                 if keep else None)
        same_instances = (instances is None and old.instance_transforms is None) or (
            instances is not None and old.instance_transforms is not None
            and np.array_equal(instances, old.instance_transforms))
        plain = {k: v for k, v in fields.items() if not k.startswith("instance_")}
        if np.array_equal(world, old.world_from_object) and same_instances and \
                same_looks(old, fields) and all(getattr(old, k) == v for k, v in plain.items()):
            return old
        return dataclasses.replace(old, world_from_object=world, instance_transforms=instances,
                                   **fields)

    def _visible(self, prim, time) -> bool:
        return UsdGeom.Imageable(prim).ComputeVisibility(time) != UsdGeom.Tokens.invisible

    def _purpose_ok(self, prim, kind) -> bool:
        if kind == CAMERA:
            return True
        return str(UsdGeom.Imageable(prim).ComputePurpose()) in self.settings.purposes

    def _snapshot(self, time, mpu, up) -> SceneSnapshot:
        by_kind = {MESH: [], CAMERA: [], LIGHT: []}
        for path in sorted(self._entries):
            entry = self._entries[path]
            if entry.kind == MESH and entry.data is not None:
                by_kind[MESH].extend(_drawn_meshes(entry))
            elif entry.data is not None:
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


def _drawn_meshes(entry) -> tuple[MeshData, ...]:
    """The entry's mesh split by its instances' materials, then by its materialBind
    subsets; cached while its data stays."""
    if entry.drawn_of is not entry.data:
        entry.drawn = tuple(part for group in split_instance_looks(entry.data)
                            for part in split_material_subsets(group))
        entry.drawn_of = entry.data
    return entry.drawn
