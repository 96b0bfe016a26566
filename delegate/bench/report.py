"""Accuracy outputs: results.json, charts (ms vs error with the Pareto front, per scene
and light), an image grid (ours / reference / error) and a markdown report."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

GRID_METHODS = ("direct", "thickness", "seed", "default")
ERROR_GAIN = 4.0          # |ours − reference| is shown ×4 so small errors are visible


def write_outputs(records, images, out: Path, config):
    (out / "results.json").write_text(json.dumps(records, indent=1, default=jsonable))
    charts = chart_pareto(records, out)
    grid = image_grid(images, out)
    (out / "report.md").write_text(markdown_report(records, charts, grid, config))


def pareto_front(points):
    """Indices of the (ms, error) points no other point beats on both."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], np.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


# the per-prim plan's presets, named as the user sets them (quality=…)
PLAN_LABELS = {"default": "auto (default)", "final": "final", "draft": "draft"}


def chart_pareto(records, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = defaultdict(list)
    for r in records:
        groups[(r["scene"], r["light"])].append(r)
    names = []
    for (scene, light), recs in sorted(groups.items()):
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for material in sorted({r["material"] for r in recs}):
            sub = [r for r in recs if r["material"] == material and r["relmse"] is not None]
            pts = [(r["ms_per_frame"], r["relmse"]) for r in sub]
            ax.scatter(*zip(*pts), label=material, s=18)
            for r, p in zip(sub, pts):
                plan = r["method"] in PLAN_LABELS          # the plan's presets stand out
                ax.annotate(PLAN_LABELS.get(r["method"], r["method"]), p,
                            fontsize=7 if plan else 5, alpha=1.0 if plan else 0.7,
                            weight="bold" if plan else "normal")
            marked = [p for r, p in zip(sub, pts) if r["method"] in PLAN_LABELS]
            if marked:
                ax.scatter(*zip(*marked), s=60, facecolors="none", edgecolors="k", lw=0.8)
            front = [pts[i] for i in pareto_front(pts)]
            ax.plot(*zip(*front), lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel("ms per frame (wall, llvmpipe)")
        ax.set_ylabel("relMSE over the object")
        ax.set_title(f"{scene}, {light} light: speed vs error (lines: Pareto fronts)")
        ax.legend(fontsize=7)
        name = f"pareto_{scene}_{light}.png"
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def image_grid(images, out: Path) -> str:
    """Rows: (scene, light, material); columns: GRID_METHODS, reference, |seed − ref|·4."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = sorted({k[:3] for k in images})
    cols = [m for m in GRID_METHODS if any(k[:3] + (m,) in images for k in images)]
    fig, axes = plt.subplots(len(rows), len(cols) + 2, figsize=(1.3 * (len(cols) + 2),
                                                                  1.3 * len(rows)), squeeze=False)
    for i, row in enumerate(rows):
        ref = images[row + ("reference",)]
        for j, name in enumerate(cols + ["reference", "error"]):
            ax = axes[i, j]
            if name == "error":
                img = np.abs(images.get(row + ("default",), images.get(row + ("seed",), ref))
                             - ref) * ERROR_GAIN
            else:
                img = images.get(row + (name,), np.zeros_like(ref))
            ax.imshow(_display(img))
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(name if name != "error" else f"|default−ref|×{ERROR_GAIN:g}", fontsize=6)
            if j == 0:
                ax.set_ylabel("/".join(row), fontsize=5)
    fig.tight_layout()
    fig.savefig(out / "grid.png", dpi=110)
    plt.close(fig)
    return "grid.png"


def markdown_report(records, charts, grid, config) -> str:
    suite = (f"Suite: scenes {', '.join(config.scenes)}; lights {', '.join(config.lights)}; "
             f"materials {', '.join(config.materials)}"
             + (f"; assets {', '.join(config.assets)} ({', '.join(config.asset_lights)}; "
                f"{', '.join(config.asset_materials)})" if config.assets else "")
             + f"; {config.width}² px, reference {config.spp} spp (Mitsuba volpathmis, "
             "index-matched null boundary, ours at η=1).")
    lines = ["# Accuracy report\n", suite + "\n", suite_tables(records, heading="## "), ""]
    lines += [f"![{c}]({c})" for c in charts] + [f"\n![grid]({grid})\n"]
    return "\n".join(lines)


def suite_tables(records, heading: str = "") -> str:
    """The mean over the suite per method, the reference's noise floor, and the best
    method per case: the tables of report.md and of the docs page's block."""
    lines = [f"{heading}Mean over the suite per method\n",
             ("| method | relMSE object | relMSE back-lit | HDR-FLIP object | k_fit (median) "
              "| relMSE after fit | ms/frame |"), "|---|---|---|---|---|---|---|"]
    by_method = defaultdict(list)
    for r in records:
        by_method[r["method"]].append(r)
    for method, recs in sorted(by_method.items(), key=lambda kv: _mean(kv[1], "relmse")):
        ks = [r["k_fit"] for r in recs if r["k_fit"] is not None]
        lines.append(f"| {method} | {_mean(recs, 'relmse'):.4f} | "
                     f"{_mean(recs, 'relmse_backlit'):.4f} | {_mean(recs, 'flip'):.4f} | "
                     f"{np.median(ks) if ks else float('nan'):.3f} | "
                     f"{_mean(recs, 'relmse_fit'):.4f} | {_mean(recs, 'ms_per_frame'):.1f} |")
    floor_r = np.mean([r["noise_floor"]["object"]["relmse"] for r in records])
    floor_f = np.mean([r["noise_floor"]["object"]["flip"] for r in records])
    lines += ["", (f"Reference noise floor (object): relMSE ≈ {floor_r:.2e} (half-difference/4), "
                   f"HDR-FLIP between the two halves ≈ {floor_f:.4f}.\n"),
              f"{heading}Best method per scene and light (lowest object relMSE)\n",
              ("| scene | light | material | best method | relMSE | default relMSE "
               "| seed relMSE | direct relMSE |"), "|---|---|---|---|---|---|---|---|"]
    cases = defaultdict(list)
    for r in records:
        cases[(r["scene"], r["light"], r["material"])].append(r)
    for key, recs in sorted(cases.items()):
        best = min(recs, key=lambda r: r["relmse"])
        get = {r["method"]: r["relmse"] for r in recs}
        lines.append(f"| {' | '.join(key)} | {best['method']} | {best['relmse']:.4f} | "
                     f"{get.get('default', float('nan')):.4f} | "
                     f"{get.get('seed', float('nan')):.4f} | "
                     f"{get.get('direct', float('nan')):.4f} |")
    return "\n".join(lines)


def _mean(recs, key):
    vals = [r[key] for r in recs if r.get(key) is not None]
    return float(np.mean(vals)) if vals else float("nan")


def _display(img):
    """Linear → display: Reinhard-free clamp with sRGB-ish gamma."""
    return np.clip(np.nan_to_num(img), 0.0, 1.0) ** (1 / 2.2)


def jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
