"""Image error metrics against a reference, over named pixel regions.

Images are (H, W, 3) linear float arrays, row 0 at the top. Regions are boolean masks
built from *our* frame's AOVs (``object``, ``interior``, ``silhouette``, ``backlit``,
``frontlit``). relMSE (ε = ``RELMSE_EPSILON``), RMSE, HDR-FLIP, the per-channel mean
ratio and the binned relMSE; their definitions: docs/accuracy.md."""

from __future__ import annotations

import numpy as np

RELMSE_EPSILON = 0.01      # radiance² units: keeps dark pixels from dominating
SILHOUETTE_BAND_PX = 2     # pixels: Gaussian/box filter and coverage mismatch zone
BIN_PX = 8                 # pixels: binned relMSE averages 8×8-pixel blocks first


def relmse(x, r, mask=None, eps: float = RELMSE_EPSILON) -> float:
    err = (np.asarray(x, np.float64) - r) ** 2 / (np.asarray(r, np.float64) ** 2 + eps)
    return float(_masked_mean(err, mask))


def rmse(x, r, mask=None) -> float:
    return float(np.sqrt(_masked_mean((np.asarray(x, np.float64) - r) ** 2, mask)))


def mean_ratio(x, r, mask=None) -> list[float]:
    sel = np.ones(x.shape[:2], bool) if mask is None else mask
    num = np.asarray(x, np.float64)[sel].sum(axis=0)
    den = np.asarray(r, np.float64)[sel].sum(axis=0)
    return [float(n / d) if d > 0 else float("nan") for n, d in zip(num, den)]


def binned(img, block: int = BIN_PX) -> np.ndarray:
    """Mean over ``block``×``block`` pixel blocks (edges cropped to whole blocks)."""
    a = np.asarray(img, np.float64)
    h, w = (a.shape[0] // block) * block, (a.shape[1] // block) * block
    a = a[:h, :w]
    return a.reshape(h // block, block, w // block, block, *a.shape[2:]).mean(axis=(1, 3))


def binned_relmse(x, r, block: int = BIN_PX) -> float:
    return relmse(binned(x, block), binned(r, block))


def flip_map(x, r) -> np.ndarray:
    """HDR-FLIP error map (H, W) of test ``x`` against reference ``r``."""
    import flip_evaluator
    ref = np.ascontiguousarray(np.maximum(r, 0.0), np.float32)
    test = np.ascontiguousarray(np.maximum(np.nan_to_num(x, nan=0.0, posinf=0.0), 0.0),
                                np.float32)
    err, _, _ = flip_evaluator.evaluate(ref, test, "HDR", applyMagma=False)
    return np.asarray(err, np.float64).reshape(ref.shape[:2])


def regions(coverage, normal=None, to_light=None, band: int = SILHOUETTE_BAND_PX) -> dict:
    """Named masks from our frame: ``coverage`` (H, W) in [0, 1], ``normal`` (H, W, 3),
    ``to_light`` a unit world vector (distant light) or None."""
    obj = np.asarray(coverage) > 0.5
    inner = _erode(obj, band)
    out = {"object": obj, "interior": inner, "silhouette": obj & ~inner}
    if normal is not None and to_light is not None:
        ndotl = np.asarray(normal) @ np.asarray(to_light, np.float64)
        out["backlit"] = inner & (ndotl < 0.0)
        out["frontlit"] = inner & (ndotl > 0.0)
    return out


def compare(x, r, masks: dict, with_flip: bool = True) -> dict:
    """{region: {relmse, rmse, flip, bias, pixels}} for every non-empty region."""
    fmap = flip_map(x, r) if with_flip else None
    out = {}
    for name, m in masks.items():
        if not m.any():
            continue
        out[name] = {"relmse": relmse(x, r, m), "rmse": rmse(x, r, m),
                     "flip": float(fmap[m].mean()) if fmap is not None else None,
                     "bias": mean_ratio(x, r, m), "pixels": int(m.sum())}
    return out


def _masked_mean(err, mask):
    if mask is None:
        return err.mean()
    return err[mask].mean() if mask.any() else np.nan


def _erode(mask, steps: int):
    out = mask.copy()
    for _ in range(steps):
        p = np.pad(out, 1, constant_values=False)
        out = out & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return out
