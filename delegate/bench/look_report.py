"""Outputs of ``hdjade bench accuracy --looks``: results.json, report.md (the scores
table, ours default against the direct-only baseline per case, whole frame and figure
pixels, and the acceptance bars ✓/✗) and PNG strips: per case ours | reference |
direct-only, one exposure for the three (the reference's bright figure pixels at
``STRIP_WHITE``), and overview.png with every case at half size."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .figure_report import srgb
from .look_score import (
    DIRECT_FRACTION_BAR,
    RATIO_BAR,
    RATIO_BAR_DOME,
    REGIONS,
    RELMSE_BAR,
    RELMSE_BAR_DOME,
)
from .report import jsonable

STRIP_COLUMNS = ("default", "reference", "direct")
STRIP_WHITE = 0.8          # display value of the reference's 99th-percentile pixel
MAX_GAIN = 8.0


def write_look_outputs(records, strips, out: Path):
    (out / "results.json").write_text(json.dumps(records, indent=1, default=jsonable))
    names = [write_look_strip(name, images, out) for name, images in strips.items()]
    if strips:
        names.insert(0, write_overview(strips, out))
    (out / "report.md").write_text(look_markdown(records, names))
    (out / "summary.md").write_text(look_summary(records))


def look_summary(records) -> str:
    """One row per case, grouped by kind of scene: the figure pixels' relMSE of our default
    and of the direct-only baseline, their ratio, our Σ per channel and which bars fail."""
    by_case: dict = {}
    for r in records:
        by_case.setdefault(r["case"], {})[r["method"]] = r
    lines = ["| kind | case | figure relMSE: default / direct (ratio) | default Σ R/G/B | bars |",
             "|---|---|---|---|---|"]
    names = {"relmse": "relMSE", "vs_direct": "0.6× direct", "ratio": "Σ"}
    for case, methods in by_case.items():
        ours, base = methods.get("default"), methods.get("direct")
        if ours is None or base is None:
            continue
        g, d = ours["scores"]["figure"], base["scores"]["figure"]
        b = ours.get("bars", {}).get("figure", {})
        failed = [names[k] for k in names if not b.get(k, True)]
        lines.append(f"| {ours['group']} | {case} | {g['relmse']:.4f} / {d['relmse']:.4f} "
                     f"({g['relmse'] / max(d['relmse'], 1e-12):.2f}) | "
                     f"{_ratio(g['mean_ratio'])} | "
                     + ("✓" if not failed else "✗ " + ", ".join(failed)) + " |")
    return "\n".join(lines) + "\n"


def exposure_gain(reference: np.ndarray) -> float:
    """The gain that puts the reference's 99th-percentile lit pixel at STRIP_WHITE."""
    lum = reference.mean(axis=-1)
    lit = lum[lum > 0]
    p = float(np.percentile(lit, 99)) if lit.size else 1.0
    return float(np.clip(STRIP_WHITE / p, 1.0 / MAX_GAIN, MAX_GAIN)) if p > 0 else 1.0


def _row(images: dict) -> tuple[np.ndarray, float]:
    gain = exposure_gain(images["reference"])
    return np.concatenate([srgb(images[c] * gain) for c in STRIP_COLUMNS if c in images],
                          axis=1), gain


def write_look_strip(name: str, images: dict, out: Path) -> str:
    from PIL import Image, ImageDraw
    row, gain = _row(images)
    img = Image.fromarray(row)
    draw = ImageDraw.Draw(img)
    w = images["reference"].shape[1]
    for j, column in enumerate(c for c in STRIP_COLUMNS if c in images):
        draw.text((4 + j * w, 4), f"{column} x{gain:.2g}" if j == 0 else column,
                  fill=(255, 255, 0))
    file = f"strip_{name}.png"
    img.save(out / file)
    return file


def write_overview(strips: dict, out: Path) -> str:
    from PIL import Image, ImageDraw
    rows, labels = [], []
    for name, images in strips.items():
        half = {k: v[::2, ::2] for k, v in images.items()}
        rows.append(_row(half)[0])
        labels.append(name)
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows]
    img = Image.fromarray(np.concatenate(rows, axis=0))
    draw = ImageDraw.Draw(img)
    h = rows[0].shape[0]
    for i, label in enumerate(labels):
        draw.text((4, 4 + i * h), label, fill=(255, 255, 0))
    file = "overview.png"
    img.save(out / file)
    return file


def _mark(ok: bool) -> str:
    return "✓" if ok else "✗"


def _ratio(v) -> str:
    return "/".join(f"{x:.2f}" for x in v)


def bars_legend() -> str:
    return (f"Bars (our default, per region): relMSE ≤ {RELMSE_BAR:g} (≤ {RELMSE_BAR_DOME:g} "
            f"for dome cases); relMSE ≤ {DIRECT_FRACTION_BAR:g} × the case's direct-only "
            f"relMSE; every channel's Σours/Σref in [{RATIO_BAR[0]:g}, {RATIO_BAR[1]:g}] "
            f"([{RATIO_BAR_DOME[0]:g}, {RATIO_BAR_DOME[1]:g}] for dome cases).")


def look_markdown(records, strip_names) -> str:
    lines = ["# Look-dev suite against Mitsuba\n",
             ("Cases authored as user stages (delegate/bench/looks.py), 256², ours at 2² "
              "samples/pixel through api.StageRenderer; reference Mitsuba volpathmis, null "
              "boundary, isotropic phase. relMSE is noise-corrected (minus the reference's "
              "own estimate); binned: over 8×8-pixel block means; figure: the translucent "
              "prims' pixels only; Σ: Σours/Σref per channel (R/G/B); ms: first frame / warm "
              "second frame.\n"),
             ("| case | method | frame relMSE | frame binned | frame Σ | figure relMSE | "
              "figure binned | figure Σ | ms | ref spp | ref noise |"), "|---" * 11 + "|"]
    for r in records:
        f, g = r["scores"]["frame"], r["scores"]["figure"]
        lines.append(f"| {r['case']} | {r['method']} | {f['relmse']:.4f} | "
                     f"{f['relmse_binned']:.4f} | {_ratio(f['mean_ratio'])} | "
                     f"{g['relmse']:.4f} | {g['relmse_binned']:.4f} | {_ratio(g['mean_ratio'])} "
                     f"| {r['ms_first']:.0f}/{r['ms_warm']:.0f} | {r['reference_spp']} | "
                     f"{f['noise_relmse']:.1e} |")
    lines += ["", "## Bars\n", bars_legend() + "\n",
              ("| case | what | frame relMSE | ≤ 0.6× direct | frame Σ | figure relMSE | "
               "≤ 0.6× direct | figure Σ | all |"), "|---" * 9 + "|"]
    for r in records:
        if "bars" not in r:
            continue
        b = r["bars"]
        cells = [_mark(b[region][k]) for region in REGIONS
                 for k in ("relmse", "vs_direct", "ratio")]
        every = all(b[region]["all"] for region in REGIONS)
        lines.append(f"| {r['case']} | {r['what']} | " + " | ".join(cells)
                     + f" | {_mark(every)} |")
    lines += ["", ("Strips: ours (default) | reference | direct-only, one exposure per case "
                   "(shown on the first column)."), ""]
    lines += [f"![{n}]({n})" for n in strip_names]
    return "\n".join(lines) + "\n"
