"""Render a :class:`MitsubaScene` with Mitsuba 3, cached on disk.

A reference is two independent half-sample renders: their mean is the image, their
difference the noise estimate (``noise_relmse``). Cache: ``<cache_dir>/<key>.exr``
(R G B, ``halfA.*``, ``halfB.*``; the key hashes the scene digest, spp and
``CACHE_VERSION``). ``allow_render=False`` raises :class:`MissingReference` instead of
path tracing; ``chunk_spp`` renders in resumable chunks (``<key>.partial.exr``)."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import HdJadeError
from ..frame import Frame
from ..io.exr import read_exr, write_exr
from .mitsuba_export import (
    IMAGE_PLACEHOLDER,
    MESH_PLACEHOLDER,
    MitsubaScene,
    sun_envmap,
    write_ply,
)

CACHE_VERSION = 1
VARIANTS = ("llvm_ad_rgb", "scalar_rgb")
LIBLLVM_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
                      "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
                      "/usr/lib/llvm-19/lib/libLLVM-19.so")
DEFAULT_CACHE = Path(os.environ.get("HDJADE_REFERENCE_CACHE",
                                    Path.home() / ".cache" / "hdjade" / "references"))


class MissingReference(HdJadeError):
    """A reference is not cached and rendering it was not allowed."""


@dataclass
class Reference:
    image: np.ndarray          # (H, W, 3) float32, mean of the halves
    half_a: np.ndarray
    half_b: np.ndarray
    spp: int
    path: Path | None
    render_s: float = 0.0      # 0 when read from the cache

    @property
    def noise_relmse(self) -> float:
        """Estimated relMSE of ``image`` against the converged answer (see module doc)."""
        from .metrics import relmse
        return relmse(self.half_a, self.half_b) / 4.0


_MI = None


def mitsuba():
    """Import Mitsuba once with the fastest variant that works (llvm needs libLLVM 19)."""
    global _MI
    if _MI is not None:
        return _MI
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for cand in LIBLLVM_CANDIDATES:
            if Path(cand).exists():
                os.environ["DRJIT_LIBLLVM_PATH"] = cand
                break
    try:
        import mitsuba as mi
    except ImportError as e:
        raise HdJadeError("Mitsuba is not installed: pip install 'hdjade[reference]'") from e
    for variant in VARIANTS:
        try:
            mi.set_variant(variant)
            break
        except (ImportError, AttributeError, RuntimeError):
            continue
    _MI = mi
    return mi


def cache_key(scene: MitsubaScene, spp: int) -> str:
    return hashlib.sha256(f"{scene.digest()}|{spp}|v{CACHE_VERSION}".encode()).hexdigest()[:24]


def render_reference(scene: MitsubaScene, spp: int, cache_dir: os.PathLike | None = None,
                     refresh: bool = False, allow_render: bool = True,
                     chunk_spp: int | None = None, pixel_type: str = "float",
                     partial: bool = False) -> Reference:
    cache_dir = Path(cache_dir or DEFAULT_CACHE)
    path = cache_dir / f"{cache_key(scene, spp)}.exr"
    if path.exists() and not refresh:
        return load_reference(path)
    staged = path.with_suffix(".partial.exr")
    if partial and not refresh and staged.exists():
        return _load_partial(staged)
    if not allow_render:
        raise MissingReference(f"reference {path} is missing: regenerate it with "
                               f"`python scenes/reference/make_references.py` (or --refresh-references)")
    cache_dir.mkdir(parents=True, exist_ok=True)
    if chunk_spp and 2 * chunk_spp < spp:
        ref = _render_chunked(scene, spp, chunk_spp, path, refresh)
    else:
        t0 = time.perf_counter()
        halves = render_halves(scene, spp)
        ref = Reference((halves[0] + halves[1]) / 2.0, halves[0], halves[1], spp, path,
                        time.perf_counter() - t0)
    _save(ref, scene, path, pixel_type)
    return ref


def _load_partial(path: Path) -> Reference:
    """A chunked render in progress as a reference at the samples it has."""
    sums, header = _read(path)
    done = int(header.get("hdjade:chunksDone", 0))
    per = int(header.get("hdjade:chunkSpp", 0))
    ka, kb = (done + 1) // 2, done // 2
    if kb == 0:
        raise MissingReference(f"{path}: one chunk only, no noise estimate yet")
    a, b = sums.half_a / ka, sums.half_b / kb
    return Reference((a * ka + b * kb) / done, a, b, per * done, path)


def _render_chunked(scene: MitsubaScene, spp: int, chunk_spp: int, path: Path,
                    refresh: bool) -> Reference:
    chunks = max(2, -(-spp // chunk_spp) // 2 * 2)      # even, so the halves are equal
    per = spp // chunks
    partial = path.with_suffix(".partial.exr")
    sums, done, spent = None, 0, 0.0
    if partial.exists() and not refresh:
        prev, header = _read(partial)
        if int(header.get("hdjade:chunkSpp", 0)) == per:
            sums = [prev.half_a, prev.half_b]
            done = int(header.get("hdjade:chunksDone", 0))
            spent = float(header.get("hdjade:renderSeconds", 0.0))
    mi = mitsuba()
    with tempfile.TemporaryDirectory(prefix="hdjade_mi_") as tmp:
        loaded = mi.load_dict(_resolve(scene, Path(tmp), mi))
        while done < chunks:
            t0 = time.perf_counter()
            img = np.array(mi.render(loaded, spp=per, seed=2 + done), dtype=np.float32)[..., :3]
            spent += time.perf_counter() - t0
            if sums is None:
                sums = [np.zeros_like(img), np.zeros_like(img)]
            sums[done % 2] += img
            done += 1
            k = [(done + 1) // 2, done // 2]               # chunks in half A, half B
            a = sums[0] / max(k[0], 1)
            b = sums[1] / max(k[1], 1) if k[1] else a
            state = Reference((a + b) / 2, sums[0], sums[1], per * done, partial, spent)
            if done < chunks:
                _save(state, scene, partial, "float",
                      {"hdjade:chunkSpp": per, "hdjade:chunksDone": done})
    half = chunks // 2
    a, b = sums[0] / half, sums[1] / half
    ref = Reference((a + b) / 2, a, b, spp, path, spent)
    partial.unlink(missing_ok=True)
    return ref


def render_halves(scene: MitsubaScene, spp: int) -> tuple[np.ndarray, np.ndarray]:
    mi = mitsuba()
    half = max(spp // 2, 1)
    with tempfile.TemporaryDirectory(prefix="hdjade_mi_") as tmp:
        loaded = mi.load_dict(_resolve(scene, Path(tmp), mi))
        images = [np.array(mi.render(loaded, spp=half, seed=seed), dtype=np.float32)[..., :3]
                  for seed in (0, 1)]
    return images[0], images[1]


def load_reference(path: os.PathLike) -> Reference:
    return _read(path)[0]


def _read(path: os.PathLike) -> tuple[Reference, dict]:
    """(the Reference, the EXR header) from one read of the file."""
    chans, header = read_exr(path)
    def rgb(prefix):
        return np.stack([chans[f"{prefix}{c}"] for c in "RGB"], axis=-1)
    return Reference(rgb(""), rgb("halfA."), rgb("halfB."), int(header.get("hdjade:spp", 0)),
                     Path(path)), header


def _save(ref: Reference, scene: MitsubaScene, path: Path, pixel_type: str = "float",
          extra: dict | None = None):
    h, w = ref.image.shape[:2]
    color = np.concatenate([ref.image, np.ones((h, w, 1), np.float32)], axis=-1)
    meta = {"hdjade:spp": int(ref.spp), "hdjade:renderSeconds": round(ref.render_s, 3),
            "hdjade:variant": str(mitsuba().variant()),
            "hdjade:scene": json.dumps(scene.description, sort_keys=True), **(extra or {})}
    frame = Frame(w, h, {"color": color, "halfA": ref.half_a, "halfB": ref.half_b}, meta)
    write_exr(path, frame, pixel_type=pixel_type, compression="zip")


def _resolve(scene: MitsubaScene, folder: Path, mi) -> dict:
    """Placeholders → PLY and EXR files in ``folder``; ``look_at`` and ``matrix`` dicts →
    transforms."""
    def walk(node):
        if isinstance(node, dict):
            if set(node) == {"look_at"}:
                la = node["look_at"]
                return mi.ScalarTransform4f().look_at(origin=la["origin"], target=la["target"],
                                                      up=la["up"])
            if set(node) == {"matrix"}:
                return mi.ScalarTransform4f(node["matrix"])
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, str) and node.startswith("<sun:"):
            x, y, z, angle, r, g, b = (float(t) for t in node[len("<sun:"):-1].split(","))
            path = folder / f"sun_{len(list(folder.glob('sun_*')))}.exr"
            mi.Bitmap(sun_envmap((x, y, z), angle, (r, g, b))).write(str(path))
            return str(path)
        if isinstance(node, str) and node.startswith("<image:"):
            name = node[len("<image:"):-1]
            path = folder / f"{name}.exr"
            mi.Bitmap(np.ascontiguousarray(scene.images[name], np.float32)).write(str(path))
            return str(path)
        if isinstance(node, str) and node.startswith("<mesh:"):
            name = node[len("<mesh:"):-1]
            ply = folder / f"{name}.ply"
            write_ply(ply, *scene.meshes[name])
            return str(ply)
        return node
    assert MESH_PLACEHOLDER.startswith("<mesh:") and IMAGE_PLACEHOLDER.startswith("<image:")
    return walk(scene.description)
