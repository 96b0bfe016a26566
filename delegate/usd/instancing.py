"""Native instancing and PointInstancers → per-instance matrices (one instancer path).

Convention: an instanced :class:`~delegate.snapshot.MeshData` has ``world_from_object =
identity`` and ``instance_transforms[i]`` = the full object→world matrix of instance i
(column-vector 4×4). One MeshData per *prototype mesh*, drawn instanced from one buffer.
The matrices of each instancer kind: docs/design.md § delegate/usd/instancing.py.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from ..dirty import Dirty

POINT_INSTANCER = "PointInstancer"
PROTOTYPE_TRAVERSAL = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
_PI_ATTRS = ("protoIndices", "positions", "orientations", "orientationsf", "scales",
             "invisibleIds", "ids", "velocities", "angularVelocities")


def _world(xcache, prim) -> np.ndarray:
    return np.array(xcache.GetLocalToWorldTransform(prim)).T


def _prototype_root(prim):
    while prim and not prim.IsPrototype():
        prim = prim.GetParent()
    return prim


def _visible(prim, time) -> bool:
    return UsdGeom.Imageable(prim).ComputeVisibility(time) != UsdGeom.Tokens.invisible


def native_world_matrices(prim, time, xcache) -> list[np.ndarray]:
    """Object→world matrices of ``prim`` once per instance of its prototype chain (one
    matrix when it is not inside a prototype)."""
    local = _world(xcache, prim)     # relative to the prototype root when in a prototype
    if not prim.IsInPrototype():
        return [local]
    root = _prototype_root(prim)
    out = []
    for inst in root.GetInstances():
        if _visible(inst, time):
            out += [w @ local for w in native_world_matrices(inst, time, xcache)]
    return out


def instance_proxy_paths(prim, time) -> list:
    """The instance-proxy path of ``prim`` (inside a prototype) for every visible instance,
    nested instances included, in native_world_matrices order."""
    if not prim.IsInPrototype():
        return [prim.GetPath()]
    root = _prototype_root(prim)
    relative = prim.GetPath().MakeRelativePath(root.GetPath())
    out = []
    for inst in root.GetInstances():
        if _visible(inst, time):
            out += [p if prim == root else p.AppendPath(relative)
                    for p in instance_proxy_paths(inst, time)]
    return out


def instancer_mesh_matrices(instancer_prim, time, xcache, is_drawable) -> dict[str, np.ndarray]:
    """mesh path → (I,4,4) object→world matrices for every drawable prim under the
    prototypes of ``instancer_prim`` (nested instancers included)."""
    out: dict[str, list[np.ndarray]] = {}
    outer = native_world_matrices(instancer_prim, time, xcache)
    _collect(instancer_prim, outer, time, xcache, is_drawable, out)
    return {path: np.array(mats) for path, mats in out.items() if mats}


def _collect(instancer_prim, outer, time, xcache, is_drawable, out):
    pi = UsdGeom.PointInstancer(instancer_prim)
    xforms = pi.ComputeInstanceTransformsAtTime(time, time, UsdGeom.PointInstancer.IncludeProtoXform,
                                                UsdGeom.PointInstancer.IgnoreMask)
    indices = np.asarray(pi.GetProtoIndicesAttr().Get(time) or [], np.int64)
    if xforms is None or len(indices) != len(xforms):
        return
    mask = np.asarray(pi.ComputeMaskAtTime(time) or [True] * len(indices), bool)
    mats = np.array([np.array(m).T for m in xforms]).reshape(-1, 4, 4)
    stage = instancer_prim.GetStage()
    for proto_index, target in enumerate(pi.GetPrototypesRel().GetForwardedTargets()):
        root = stage.GetPrimAtPath(target)
        chosen = mats[(indices == proto_index) & mask]
        if not root or len(chosen) == 0:
            continue
        root_inv = np.linalg.inv(_world(xcache, root))
        frames = [o @ t for o in outer for t in chosen]
        it = iter(Usd.PrimRange(root, PROTOTYPE_TRAVERSAL))
        for prim in it:
            rel = root_inv @ _world(xcache, prim)
            if prim.GetTypeName() == POINT_INSTANCER and prim != instancer_prim:
                _collect(prim, [f @ rel for f in frames], time, xcache, is_drawable, out)
                it.PruneChildren()
            elif is_drawable(prim):
                out.setdefault(str(prim.GetPath()), []).extend(f @ rel for f in frames)


def instancer_drawables(instancer_prim, is_drawable) -> list:
    """Drawable prims under the prototypes of an instancer (nested instancers included)."""
    found = []
    pi = UsdGeom.PointInstancer(instancer_prim)
    stage = instancer_prim.GetStage()
    for target in pi.GetPrototypesRel().GetForwardedTargets():
        root = stage.GetPrimAtPath(target)
        if not root:
            continue
        it = iter(Usd.PrimRange(root, PROTOTYPE_TRAVERSAL))
        for prim in it:
            if prim.GetTypeName() == POINT_INSTANCER:
                found += instancer_drawables(prim, is_drawable)
                it.PruneChildren()
            elif is_drawable(prim):
                found.append(prim)
    return found


def instancer_varying(instancer_prim) -> Dirty:
    """TRANSFORM | INSTANCER when any instancing attribute or the instancer's transform
    may change with time."""
    varies = UsdGeom.Xformable(instancer_prim).TransformMightBeTimeVarying() or any(
        instancer_prim.GetAttribute(n).ValueMightBeTimeVarying()
        for n in _PI_ATTRS if instancer_prim.HasAttribute(n))
    return Dirty.TRANSFORM | Dirty.INSTANCER if varies else Dirty.CLEAN


def native_varying(prim) -> Dirty:
    """TRANSFORM when the transform of any instance of ``prim``'s prototype may vary."""
    if not prim.IsInPrototype():
        return Dirty.CLEAN
    for inst in _prototype_root(prim).GetInstances():
        anc = inst
        while anc and not anc.IsPseudoRoot():
            x = UsdGeom.Xformable(anc)
            if x and x.TransformMightBeTimeVarying():
                return Dirty.TRANSFORM | Dirty.INSTANCER
            anc = anc.GetParent()
    return Dirty.CLEAN
