"""UsdSkel for the scene delegate: skinned points, normals and transforms at a time code,
as UsdSkelImaging does (skinned points in skeleton space, blendshapes first).

The scene delegate owns one :class:`SkelDeformers` per stage (``invalidate`` after a
resync); nothing here holds GL resources, and ``pxr.UsdSkel`` is imported only once a
stage has a SkelRoot. The contract: docs/design.md § delegate/usd/skel.py.
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom, Vt

from ..dirty import Dirty
from .diagnostics import Diagnostics

PREDICATE = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
SKEL_ROOT, SKELETON = "SkelRoot", "Skeleton"     # schema names (UsdSkel.Root, .Skeleton)
_ANIM_JOINT_ATTRS = ("translations", "rotations", "scales")
_PER_POINT = (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying)


class SkelDeformers:
    """Every skinning target under the stage's SkelRoots, found once with ``UsdSkel.Cache``."""

    def __init__(self, stage: Usd.Stage):
        self.stage = stage
        self._targets: dict[str, tuple] | None = None     # path → (SkinningQuery, SkeletonQuery)
        self._xforms: dict = {}                            # (skeleton path, time) → xforms

    def invalidate(self):
        """Forget the bindings (after prims were added, removed or re-bound)."""
        self._targets = None
        self._xforms = {}

    def is_skinned(self, prim) -> bool:
        return str(prim.GetPath()) in self._bindings()

    def driven_by(self, prim_path) -> list[str]:
        """Skinned prims whose Skeleton or SkelAnimation is ``prim_path`` (an edited prim).
        Any edit also drops the cached joint transforms, which would be stale."""
        self._xforms = {}
        if self._targets is None:
            return []
        path = str(prim_path)
        return [p for p, (_q, skel_query) in self._targets.items()
                if path in (str(skel_query.GetPrim().GetPath()), _anim_path(skel_query))]

    def world_from_object(self, prim, time, xcache: UsdGeom.XformCache) -> np.ndarray:
        """Column-vector world_from_object for any prim, skinned or not (see module doc)."""
        target = self._bindings().get(str(prim.GetPath()))
        if target is None or not target[0].HasJointInfluences():
            return np.array(xcache.GetLocalToWorldTransform(prim)).T
        query, skel_query = target
        skel_world = xcache.GetLocalToWorldTransform(skel_query.GetPrim())
        if prim.IsA(UsdGeom.PointBased):
            return np.array(skel_world).T
        rigid = query.ComputeSkinnedTransform(self._skinning_xforms(skel_query, time), time)
        if rigid is None:       # bad influences: UsdSkel warned; draw it undeformed
            return np.array(xcache.GetLocalToWorldTransform(prim)).T
        return np.array(rigid * skel_world).T

    def reader_args(self, prim, time) -> dict:
        """Extra keyword arguments for the prim's geometry reader: a deformer for meshes."""
        target = self._bindings().get(str(prim.GetPath()))
        if target is None or not prim.IsA(UsdGeom.Mesh):
            return {}
        return {"deformer": MeshDeformer(*target, self._skinning_xforms(target[1], time), time)}

    def _skinning_xforms(self, skel_query, time):
        key = (str(skel_query.GetPrim().GetPath()), _time_key(time))
        if key not in self._xforms:
            if len(self._xforms) > 64:          # one frame's worth is all that is reused
                self._xforms.clear()
            self._xforms[key] = skel_query.ComputeSkinningTransforms(time)
        return self._xforms[key]

    def _bindings(self) -> dict[str, tuple]:
        if self._targets is None:
            self._targets = {}
            cache = None
            for prim in Usd.PrimRange(self.stage.GetPseudoRoot(), PREDICATE):
                if prim.IsA(SKEL_ROOT):
                    UsdSkel = _usd_skel()
                    if cache is None:
                        cache = UsdSkel.Cache()
                    self._add_root(cache, UsdSkel.Root(prim))
        return self._targets

    def _add_root(self, cache, root):
        cache.Populate(root, PREDICATE)
        for binding in cache.ComputeSkelBindings(root, PREDICATE):
            skel_query = cache.GetSkelQuery(binding.GetSkeleton())
            if not skel_query:
                continue
            for query in binding.GetSkinningTargets():
                if query.HasJointInfluences() or query.HasBlendShapes():
                    self._targets[str(query.GetPrim().GetPath())] = (query, skel_query)


class MeshDeformer:
    """Deforms one mesh's authored points and normals at one time code (see module doc).
    Built by :meth:`SkelDeformers.reader_args`; used once by ``read_mesh_geometry``."""

    def __init__(self, query, skel_query, skinning_xforms, time):
        self.query = query
        self.skel_query = skel_query
        self.xforms = skinning_xforms if query.HasJointInfluences() else None
        self.time = time
        self.path = str(query.GetPrim().GetPath())
        self._blend = _BlendShapes.of(query, skel_query, time)

    def deform_points(self, points: np.ndarray, diag: Diagnostics) -> np.ndarray:
        pts = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, np.float32))
        if self._blend is not None and not self._blend.apply(pts, self._blend.point_offsets):
            diag.problem(self.path, "skel:blendShapes", "blendshape offsets do not fit the points",
                         recoverable=True, consequence="blendshapes ignored")
        if self.xforms is not None and not self.query.ComputeSkinnedPoints(self.xforms, pts,
                                                                           self.time):
            diag.problem(self.path, "primvars:skel:jointIndices",
                         f"joint influences do not match the {len(pts)} points")
        return np.asarray(pts, np.float64)

    def deform_normals(self, normals: np.ndarray, interpolation: str, face_vertex_indices,
                       n_points: int, diag: Diagnostics) -> np.ndarray | None:
        """Deformed normals, or None when their interpolation cannot be skinned (the mesh
        reader then computes them from the skinned points)."""
        if interpolation not in (*_PER_POINT, UsdGeom.Tokens.faceVarying):
            diag.problem(self.path, "normals", f"{interpolation} normals cannot be skinned",
                         recoverable=True, consequence="normals recomputed from skinned points")
            return None
        nrm = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(normals, np.float32))
        if self._blend is not None and interpolation in _PER_POINT:
            self._blend.apply(nrm, self._blend.normal_offsets())
            nrm = Vt.Vec3fArray.FromNumpy(_normalized(np.asarray(nrm)))
        if self.xforms is not None:
            self._skin_normals(nrm, interpolation, face_vertex_indices, n_points)
        return np.asarray(nrm, np.float32)

    def _skin_normals(self, nrm, interpolation, face_vertex_indices, n_points):
        k = self.query.GetNumInfluencesPerComponent()
        indices, weights = self.query.ComputeVaryingJointInfluences(n_points, self.time)
        indices = np.asarray(indices, np.int32).reshape(-1, k)
        weights = np.asarray(weights, np.float32).reshape(-1, k)
        if interpolation == UsdGeom.Tokens.faceVarying:       # influences per face corner
            indices, weights = indices[face_vertex_indices], weights[face_vertex_indices]
        xforms = self.xforms
        mapper = self.query.GetJointMapper()
        if mapper and not mapper.IsIdentity():     # skeleton order → the mesh's skel:joints
            xforms = mapper.RemapTransforms(xforms, Vt.Matrix4dArray())
        joints = Vt.Matrix3dArray.FromNumpy(_inverse_transpose3(np.asarray(xforms)))
        bind = _inverse_transpose3(np.asarray(self.query.GetGeomBindTransform(self.time))[None])[0]
        _usd_skel().SkinNormals(self.query.GetSkinningMethod(), _matrix3d(bind), joints,
                            Vt.IntArray.FromNumpy(indices.ravel()),
                            Vt.FloatArray.FromNumpy(weights.ravel()), k, nrm)


class _BlendShapes:
    """Sub-shape weights of one prim's blendshapes at one time (UsdSkel.BlendShapeQuery)."""

    def __init__(self, query, weights):
        """``query``: a ``UsdSkel.BlendShapeQuery``."""
        self.query = query
        sub = query.ComputeSubShapeWeights(weights)
        self.sub_weights, self.shape_indices, self.sub_indices = sub
        self.point_indices = query.ComputeBlendShapePointIndices()
        self.point_offsets = query.ComputeSubShapePointOffsets()

    @classmethod
    def of(cls, skinning_query, skel_query, time) -> _BlendShapes | None:
        anim = skel_query.GetAnimQuery()
        if not skinning_query.HasBlendShapes() or not anim:
            return None
        weights = anim.ComputeBlendShapeWeights(time)
        mapper = skinning_query.GetBlendShapeMapper()
        if mapper and not mapper.IsIdentity():
            weights = mapper.Remap(weights)
        UsdSkel = _usd_skel()
        query = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(skinning_query.GetPrim()))
        return cls(query, weights) if len(weights) == query.GetNumBlendShapes() else None

    def apply(self, values, sub_shape_offsets) -> bool:
        return self.query.ComputeDeformedPoints(self.sub_weights, self.shape_indices,
                                                self.sub_indices, self.point_indices,
                                                sub_shape_offsets, values)

    def normal_offsets(self) -> list:
        """Per sub-shape ``normalOffsets`` in the query's order: per blendshape the sub-shapes
        are sorted by weight, so of the two that are not inbetweens the null shape (0)
        comes before the primary shape (1)."""
        q = self.query
        out, seen = [], set()
        for s in range(q.GetNumSubShapes()):
            inbetween, shape = q.GetInbetween(s), q.GetBlendShapeIndex(s)
            if inbetween:
                out.append(inbetween.GetNormalOffsets() or Vt.Vec3fArray())
            elif shape not in seen:                          # the null shape
                seen.add(shape)
                out.append(Vt.Vec3fArray())
            else:
                attr = q.GetBlendShape(shape).GetNormalOffsetsAttr()
                out.append(attr.Get() or Vt.Vec3fArray())
        return out


def is_skel_scaffolding(prim) -> bool:
    """SkelRoot and Skeleton are Boundable but draw nothing themselves (bones are not
    drawn); the traversal goes on below them instead of reporting them unsupported."""
    return prim.IsA(SKEL_ROOT) or prim.IsA(SKELETON)


def skinning_varying_mask(prim) -> Dirty:
    """Bits a skinned prim gets from its skeleton and animation changing with time:
    POINTS|NORMALS for deformed meshes (TRANSFORM for rigid non-mesh prims) when joint
    transforms or blendshape weights are time-sampled, TRANSFORM when the Skeleton moves.
    Found without a cache (it runs once per prim at populate time)."""
    if not _under_skel_root(prim):      # no binding outside a SkelRoot: no UsdSkel import
        return Dirty.CLEAN
    UsdSkel = _usd_skel()
    binding = UsdSkel.BindingAPI(prim)
    if not _has_skel_data(prim, binding):
        return Dirty.CLEAN
    skeleton = binding.GetInheritedSkeleton()
    if not skeleton:
        return Dirty.CLEAN
    anim_prim = UsdSkel.BindingAPI(skeleton.GetPrim()).GetInheritedAnimationSource()
    mask = Dirty.CLEAN
    joints = binding.GetJointIndicesAttr().HasAuthoredValue()
    shapes = binding.GetBlendShapesAttr().HasAuthoredValue()
    if anim_prim and _anim_varies(anim_prim, joints, shapes):
        mask |= Dirty.POINTS | Dirty.NORMALS if prim.IsA(UsdGeom.PointBased) else Dirty.TRANSFORM
    if _transform_might_vary(skeleton.GetPrim()):
        mask |= Dirty.TRANSFORM
    return mask


def _anim_path(skel_query) -> str | None:
    anim = skel_query.GetAnimQuery()
    return str(anim.GetPrim().GetPath()) if anim else None


def _has_skel_data(prim, binding) -> bool:
    return _usd_skel().IsSkinnablePrim(prim) and (binding.GetJointIndicesAttr().HasAuthoredValue()
                                              or binding.GetBlendShapesAttr().HasAuthoredValue())


def _under_skel_root(prim) -> bool:
    while prim and not prim.IsPseudoRoot():
        if prim.IsA(SKEL_ROOT):
            return True
        prim = prim.GetParent()
    return False


def _anim_varies(anim_prim, joints: bool, shapes: bool) -> bool:
    names = _ANIM_JOINT_ATTRS * joints + ("blendShapeWeights",) * shapes
    return any((a := anim_prim.GetAttribute(n)) and a.ValueMightBeTimeVarying() for n in names)


def _transform_might_vary(prim) -> bool:
    while prim and not prim.IsPseudoRoot():
        xformable = UsdGeom.Xformable(prim)
        if xformable and xformable.TransformMightBeTimeVarying():
            return True
        prim = prim.GetParent()
    return False


def _inverse_transpose3(matrices: np.ndarray) -> np.ndarray:
    """(J,3,3) inverse-transpose of the linear parts of (J,4,4) row-vector matrices."""
    return np.ascontiguousarray(np.linalg.inv(matrices[:, :3, :3]).transpose(0, 2, 1))


def _matrix3d(m: np.ndarray):
    return Gf.Matrix3d(*m.ravel().tolist())


def _normalized(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 0, v / np.where(length > 0, length, 1), v).astype(np.float32)


def _time_key(time):
    return "default" if isinstance(time, Usd.TimeCode) and time.IsDefault() else \
        float(time.GetValue() if isinstance(time, Usd.TimeCode) else time)


def _usd_skel():
    """``pxr.UsdSkel``, imported on first use (see the module doc)."""
    from pxr import UsdSkel
    return UsdSkel
