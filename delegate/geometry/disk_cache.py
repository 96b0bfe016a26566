"""On-disk cache of decimated proxies (``GpuMesh.ensure_proxy``), keyed by the mesh's
points, triangles and triangle budget, so a fresh process (one ``hdjade record`` per
frame on a farm) skips the decimation and the scipy import the nearest-vertex map needs.

Folder: ``$HDJADE_CACHE_DIR/proxies``, else ``$XDG_CACHE_HOME/hdjade/proxies``, else
``~/.cache/hdjade/proxies``. Entries are written atomically; an unreadable or unwritable
cache is ignored (it only costs time).
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)
FORMAT = 2   # bump when the proxy construction changes


def cache_dir() -> Path:
    root = os.environ.get("HDJADE_CACHE_DIR")
    if root:
        return Path(root) / "proxies"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "hdjade" / "proxies"


def _key(points: np.ndarray, indices: np.ndarray, max_triangles: int) -> str:
    import hashlib
    h = hashlib.blake2b(digest_size=20)
    h.update(f"{FORMAT}:{max_triangles}:{points.dtype}:{points.shape}:{indices.shape}".encode())
    h.update(np.ascontiguousarray(points).tobytes())
    h.update(np.ascontiguousarray(indices).tobytes())
    return h.hexdigest()


def load(points, indices, max_triangles) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(nearest-vertex map, proxy faces, proxy error) or None."""
    path = cache_dir() / f"{_key(points, indices, max_triangles)}.npz"
    try:
        with np.load(path) as z:
            return z["vertex_map"], z["faces"], float(z["error"])
    except (OSError, KeyError, ValueError):
        return None


def store(points, indices, max_triangles, vertex_map, faces, error: float):
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp.npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, vertex_map=np.asarray(vertex_map, np.int64),
                     faces=np.asarray(faces, np.int64), error=np.float64(error))
        os.replace(tmp, folder / f"{_key(points, indices, max_triangles)}.npz")
    except OSError as e:
        log.debug("proxy cache not written (%s)", e)


# --- the translucency plan's thickness measure (geometry/measure.inward_chords) ----------
MEASURE_FORMAT = 4   # bump when inward_chords changes


def measure_key(points, indices) -> str:
    return _key(np.asarray(points), np.asarray(indices), -1000 - MEASURE_FORMAT)


def load_measure(key: str) -> dict | None:
    """{chords, normals, widths, areas, seen} or None."""
    try:
        with np.load(cache_dir() / f"measure_{key}.npz") as z:
            return {k: z[k] for k in ("chords", "normals", "widths", "areas", "seen")}
    except (OSError, KeyError, ValueError):
        return None


def store_measure(key: str, **arrays):
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp.npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **{k: np.asarray(v, np.float64) for k, v in arrays.items()})
        os.replace(tmp, folder / f"measure_{key}.npz")
    except OSError as e:
        log.debug("measure cache not written (%s)", e)
