"""``hdjade bench accuracy --looks``: the look-dev suite (``looks.py``) scored against its
committed Mitsuba references, with the product's acceptance bars.

Every case is rendered through its authored stage by ``api.StageRenderer`` (as
``run_figures`` does) with each :data:`LOOK_METHODS` entry — our default and the
direct-only baseline — at the figure suite's 256² and 2² samples per pixel. Scores, each
over the whole frame and over the figure's pixels only (the translucent prims' coverage,
rendered once more with every other prim hidden and no dome background, > ½):
relMSE minus the reference's own noise relMSE, the same over 8×8-pixel block means
(binned; blocks at least half figure for the figure score) and Σours/Σref per channel;
and ms per frame: the first frame's wall (a fresh renderer) and a warm second frame.

Bars (:func:`bars`): relMSE ≤ 0.13 (0.15 for dome cases), relMSE ≤ 0.6 × the case's
direct-only relMSE, every channel ratio in [0.6, 1.4] ([0.6, 1.25] for domes).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..reference import metrics as M
from ..reference.metrics import BIN_PX, binned
from ..settings import RenderSettings
from .accuracy import FIGURE_PIXEL_SAMPLES, method_overrides, plan_tiers

LOOK_METHODS = {"default": {}, "direct": {"translucency": False}}
REGIONS = ("frame", "figure")
RELMSE_BAR = 0.13
RELMSE_BAR_DOME = 0.15
DIRECT_FRACTION_BAR = 0.6                 # ours ≤ this × the direct-only relMSE
RATIO_BAR = (0.6, 1.4)
RATIO_BAR_DOME = (0.6, 1.25)
FIGURE_COVERAGE = 0.5                     # a figure pixel: translucent coverage above this


def figure_binned_relmse(x, r, mask, block: int = BIN_PX) -> float:
    """relMSE of block means over the blocks at least half inside ``mask``."""
    inside = binned(mask.astype(np.float64), block) >= FIGURE_COVERAGE
    if not inside.any():
        return float("nan")
    return M.relmse(binned(x, block)[inside], binned(r, block)[inside])


def score_look(ours, ref, mask) -> dict:
    """{"frame": …, "figure": …} scores of ``ours`` (H, W, 3) against a Reference; each
    relMSE has the reference's own noise estimate (half A vs B, ÷4) subtracted."""
    whole = np.ones(mask.shape, bool)
    out = {}
    for region, m in (("frame", whole), ("figure", mask)):
        noise = M.relmse(ref.half_a, ref.half_b, m) / 4.0
        noise_binned = figure_binned_relmse(ref.half_a, ref.half_b, m) / 4.0
        out[region] = {"relmse": M.relmse(ours, ref.image, m) - noise,
                       "relmse_binned": figure_binned_relmse(ours, ref.image, m) - noise_binned,
                       "mean_ratio": M.mean_ratio(ours, ref.image, m),
                       "noise_relmse": noise, "pixels": int(m.sum())}
    return out


def bars(default: dict, direct: dict, dome: bool) -> dict:
    """Per region, the three acceptance bars of our default against the direct-only
    baseline's record: {"relmse", "vs_direct", "ratio", "all"} → bool."""
    cap = RELMSE_BAR_DOME if dome else RELMSE_BAR
    lo, hi = RATIO_BAR_DOME if dome else RATIO_BAR
    out = {}
    for region in REGIONS:
        ours, base = default["scores"][region], direct["scores"][region]
        checks = {"relmse": ours["relmse"] <= cap,
                  "vs_direct": ours["relmse"] <= DIRECT_FRACTION_BAR * base["relmse"],
                  "ratio": all(lo <= v <= hi for v in ours["mean_ratio"])}
        out[region] = {**checks, "all": all(checks.values())}
    return out


def render_look(ctx, stage_path: Path, settings: RenderSettings, hide=()):
    """(RGB image, ms of the first frame, ms of the warm second frame, the plan's tiers)
    of a stage through ``api.StageRenderer``."""
    from ..api import StageRenderer
    from .figures import CAMERA_PATH
    t0 = time.perf_counter()
    with StageRenderer(str(stage_path), CAMERA_PATH, settings, ctx=ctx) as r:
        r.render(aovs=("color",))
        first = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        frame = r.render(aovs=("color",))
        warm = (time.perf_counter() - t0) * 1e3
    return frame["color"][..., :3].astype(np.float64), first, warm, plan_tiers(frame.stats)


def figure_coverage(ctx, stage_path: Path, settings: RenderSettings, keep) -> np.ndarray:
    """(H, W) coverage of the prims in ``keep``: the stage rendered with every other mesh
    prim made invisible (in memory) and no dome background."""
    from pxr import UsdGeom

    from ..api import StageRenderer
    from .figures import CAMERA_PATH
    with StageRenderer(str(stage_path), CAMERA_PATH,
                       settings.replace(dome_background=False), ctx=ctx) as r:
        for prim in r.stage.Traverse():
            if prim.IsA(UsdGeom.Gprim) and str(prim.GetPath()) not in keep:
                UsdGeom.Imageable(prim).MakeInvisible()
        return r.render(aovs=("color",))["color"][..., 3].astype(np.float64)


def _repo_path(path) -> str:
    """``path`` relative to the repository when it lies inside it (committed references)."""
    from .looks import LOOK_REFERENCES
    repo = LOOK_REFERENCES.parents[2]
    try:
        return str(Path(path).resolve().relative_to(repo))
    except ValueError:
        return str(path)


def run_looks(out: Path, cases=None, allow_render: bool = False, refresh: bool = False,
              log=lambda message: None) -> tuple[list[dict], dict]:
    """Every look case × :data:`LOOK_METHODS` against its reference: (records, images by
    case for the strips; ``look_report.write_look_outputs`` writes both under ``out``).
    Cases without a reference are skipped (logged) unless ``allow_render``."""
    from ..gl.context import create_context
    from ..reference.render import MissingReference
    from .figures import IMAGE_SIZE
    from .looks import LOOK_CASES, look_case, look_reference, translucent_prims
    out.mkdir(parents=True, exist_ok=True)
    base = RenderSettings(width=IMAGE_SIZE, height=IMAGE_SIZE,
                          pixel_samples=FIGURE_PIXEL_SAMPLES)
    records, strips = [], {}
    ctx = create_context()
    try:
        for name in cases or LOOK_CASES:
            case = LOOK_CASES[name]
            try:
                ref = look_reference(name, allow_render=allow_render, refresh=refresh,
                                     partial=not allow_render)
            except MissingReference as e:
                log(f"{name}: skipped, {e}")
                continue
            stage_path, snapshot, _ = look_case(name, out / "stages")
            mask = figure_coverage(ctx, stage_path, base, translucent_prims(snapshot)) \
                > FIGURE_COVERAGE
            log(f"{name}: reference {ref.spp} spp, noise relMSE {ref.noise_relmse:.2e}, "
                f"{int(mask.sum())} figure pixels")
            images, by_method = {"reference": ref.image}, {}
            for method, overrides in LOOK_METHODS.items():
                img, first, warm, tiers = render_look(ctx, stage_path,
                                                      method_overrides(base, overrides))
                rec = {"case": name, "group": case.group, "what": case.what,
                       "method": method, "overrides": overrides, "dome": case.is_dome,
                       "reference_spp": ref.spp, "reference": _repo_path(ref.path),
                       "scores": score_look(img, ref, mask), "ms_first": round(first, 1),
                       "ms_warm": round(warm, 1), "tiers": tiers}
                log(f"  {method}: " + ", ".join(
                    f"{region} relMSE {rec['scores'][region]['relmse']:.4f} Σ "
                    + "/".join(f"{v:.2f}" for v in rec["scores"][region]["mean_ratio"])
                    for region in REGIONS) + f", {first:.0f}/{warm:.0f} ms")
                records.append(rec)
                images[method] = img
                by_method[method] = rec
            by_method["default"]["bars"] = bars(by_method["default"], by_method["direct"],
                                                case.is_dome)
            strips[name] = images
    finally:
        ctx.release()
    return records, strips
