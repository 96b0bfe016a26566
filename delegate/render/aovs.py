"""The AOV registry (GL-free): which forward-pass attachment each AOV comes from, how its
supersamples are filtered into a pixel, and its storage type.

One entry per AOV (``AOVS``); the forward pass allocates only the attachments the
requested AOVs name (``attachments_for``), the resolve pass (``glsl/resolve.frag``)
filters them on the GPU and :func:`resolve_reference` is its numpy twin (the filtering
rules every reference comparison depends on):

* colour-like AOVs (``color``, ``direct``, ``translucency``): box mean over the S×S
  samples (premultiplied colour stays consistent at silhouettes);
* ``normal``: box mean, renormalised (0 where nothing was drawn);
* ``depth``: the nearest covered sample (FAR_DEPTH where none is);
* ``primId``: the pixel's first sample (top-left), NO_PRIM where it is empty (ids are
  never averaged);
* ``thickness``: the coverage-weighted mean over the covered samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NO_PRIM = -1.0
FAR_DEPTH = 1.0
# Forward-pass attachments in location order (colour is always location 0).
ATTACHMENTS = ("color", "direct", "translucency", "normal", "aux")
# aux channels: thickness, window depth, prim id, coverage (1 where a surface was drawn)
AUX_THICKNESS, AUX_DEPTH, AUX_PRIM, AUX_COVERAGE = range(4)


@dataclass(frozen=True)
class AovSpec:
    name: str
    channels: int           # channels in the Frame array and the EXR layer
    attachment: str         # forward-pass attachment the AOV is filtered from
    filter: str             # box | box_normalized | nearest_depth | first_sample | coverage_mean
    always_float: bool      # stored as float32 even when the output is half
    resolve_id: int         # RESOLVE_* in glsl/resolve.frag


AOVS: dict[str, AovSpec] = {s.name: s for s in (
    AovSpec("color", 4, "color", "box", False, 0),
    AovSpec("direct", 3, "direct", "box", False, 1),
    AovSpec("translucency", 3, "translucency", "box", False, 2),
    AovSpec("normal", 3, "normal", "box_normalized", False, 3),
    AovSpec("depth", 1, "aux", "nearest_depth", True, 4),
    AovSpec("primId", 1, "aux", "first_sample", True, 5),
    AovSpec("thickness", 1, "aux", "coverage_mean", True, 6),
)}


def attachments_for(aovs) -> tuple[str, ...]:
    """Forward attachments the AOVs need, in location order; colour always."""
    wanted = {"color"} | {AOVS[a].attachment for a in aovs}
    return tuple(a for a in ATTACHMENTS if a in wanted)


def resolved_dtype(aov: str, half: bool) -> str:
    """moderngl dtype of a resolved AOV target: 'f2' for colour-like AOVs of a half output."""
    return "f2" if half and not AOVS[aov].always_float else "f4"


def resolved_components(aov: str) -> int:
    """Channels of the resolved texture (RGB AOVs live in RGBA: RGB float targets are
    not colour-renderable in core GL; readback asks for the AOV's own channels)."""
    return 4 if AOVS[aov].channels >= 3 else 1


def resolve_reference(samples: dict, pixel_samples: int, aovs) -> dict[str, np.ndarray]:
    """Numpy twin of ``glsl/resolve.frag``: supersampled attachments (row 0 = top) →
    requested AOVs at image resolution, float32."""
    s = pixel_samples

    def blocks(a):
        h, w, c = a.shape
        return a.reshape(h // s, s, w // s, s, c)
    aux = blocks(samples["aux"]) if "aux" in samples else None
    covered = aux[..., AUX_COVERAGE] > 0 if aux is not None else None
    out = {}
    for name in aovs:
        spec = AOVS[name]
        if spec.filter in ("box", "box_normalized"):
            arr = blocks(samples[spec.attachment]).mean(axis=(1, 3))[..., : spec.channels]
            if spec.filter == "box_normalized":
                norm = np.linalg.norm(arr, axis=2, keepdims=True)
                arr = np.where(norm > 0, arr / np.maximum(norm, 1e-12), 0.0)
            out[name] = arr
        elif spec.filter == "nearest_depth":
            depth = np.where(covered, aux[..., AUX_DEPTH], FAR_DEPTH)
            out[name] = depth.min(axis=(1, 3))[..., None]
        elif spec.filter == "first_sample":
            ids = np.where(covered, aux[..., AUX_PRIM], NO_PRIM)
            out[name] = ids[:, 0, :, 0][..., None]
        elif spec.filter == "coverage_mean":
            t = (aux[..., AUX_THICKNESS] * aux[..., AUX_COVERAGE]).sum(axis=(1, 3))
            out[name] = (t / np.maximum(aux[..., AUX_COVERAGE].sum(axis=(1, 3)), 1e-12))[..., None]
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in out.items()}


def glsl_defines() -> dict[str, object]:
    """The aux layout and empty-pixel values as ``#define``s (forward and resolve shaders)."""
    return {"AUX_THICKNESS": AUX_THICKNESS, "AUX_DEPTH": AUX_DEPTH, "AUX_PRIM": AUX_PRIM,
            "AUX_COVERAGE": AUX_COVERAGE, "FAR_DEPTH": float(FAR_DEPTH),
            "NO_PRIM": float(NO_PRIM)}
