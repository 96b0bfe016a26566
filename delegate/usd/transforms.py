"""World transforms the scene delegate hands to the draw stage must be usable: finite,
with an invertible 3×3 linear part (the forward pass needs ``inverse(M₃ₓ₃)ᵀ`` for
normals and the camera needs ``inverse(world_from_camera)``).

A degenerate matrix (``weird_matrix_transform.usda``: rows (1,2,3,4)…(13,14,15,1), rank 2;
a zero scale) is bad input: strict mode raises PrimDataError naming the prim, otherwise
the prim is skipped with one warning. For instanced meshes only the degenerate instances
are dropped (one warning with their count).
"""

from __future__ import annotations

import numpy as np

from .diagnostics import Diagnostics

# |det(M)| / Π‖column‖ (unitless, 1 for orthogonal columns) below which the linear part
# counts as singular: scale-invariant, so a tiny but well-shaped object is kept
SINGULAR_DET_RATIO = 1e-9
TRANSFORM_ATTRIBUTE = "xformOp"      # the attribute named in messages (any op, or a parent's)


def degenerate(matrices: np.ndarray) -> np.ndarray:
    """(N,) bool: which (N,4,4) column-vector matrices are non-finite or singular."""
    linear = matrices[:, :3, :3]
    finite = np.isfinite(matrices).all(axis=(1, 2))
    safe = np.where(finite[:, None, None], linear, 0.0)
    norms = np.linalg.norm(safe, axis=1).prod(axis=1)          # product of column lengths
    det = np.abs(np.linalg.det(safe))
    return ~finite | (norms <= 0.0) | (det <= SINGULAR_DET_RATIO * norms)


def check_world(path: str, world: np.ndarray, diag: Diagnostics):
    """Raise SkipPrim (after one warning) or PrimDataError when ``world`` is degenerate."""
    if degenerate(world[None])[0]:
        diag.problem(path, TRANSFORM_ATTRIBUTE, _reason(world))


def check_instances(path: str, world: np.ndarray, instances: np.ndarray,
                    diag: Diagnostics) -> np.ndarray:
    """``instances`` without the ones whose full transform is degenerate."""
    bad = degenerate(world @ instances) if len(instances) else np.zeros(0, bool)
    if bad.all() and len(bad):
        diag.problem(path, TRANSFORM_ATTRIBUTE, f"all {len(bad)} instance transforms are "
                     "singular or non-finite")
    if bad.any():
        diag.problem(path, TRANSFORM_ATTRIBUTE, f"{int(bad.sum())} of {len(bad)} instance "
                     "transforms are singular or non-finite", recoverable=True,
                     consequence="those instances dropped")
    return instances[~bad]


def _reason(world: np.ndarray) -> str:
    if not np.isfinite(world).all():
        return "world transform has non-finite values"
    rank = int(np.linalg.matrix_rank(world[:3, :3]))
    return f"world transform is singular (3×3 part of rank {rank}: no inverse for normals)"
