"""Outputs of ``hdjade bench accuracy --figures``: results.json, report.md (one row per
case × method) and one PNG strip per case: for each method, ours | reference | |error|×4,
sRGB-encoded after clamping to [0, 1]."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..reference.metrics import BIN_PX
from .figures import LIGHT_ANGLES, MATERIALS
from .report import ERROR_GAIN, jsonable

OVERVIEW_METHODS = ("seed", "default", "reference")   # columns of the overview images
OVERVIEW_EXPOSURE = {"back": 4.0, "front": 1.0}      # back-lit frames are dark: ×4
# the default's Σours/Σref bars per light (docs/accuracy.md); a ratio outside gets ✗
RATIO_BARS = {"back": (0.6, 1.4), "front": (0.6, 1.25)}
# methods that are the default's own plan (not alternatives to it)
PLAN_METHODS = ("default", "final")


def write_figure_outputs(records, strips, out: Path, spp: int):
    (out / "results.json").write_text(json.dumps(records, indent=1, default=jsonable))
    names = [write_strip(case, images, out) for case, images in strips.items()]
    for light in sorted({case[1] for case in strips}):
        names.insert(0, write_overview({c: i for c, i in strips.items() if c[1] == light},
                                       light, out))
    (out / "report.md").write_text(figure_markdown(records, names, spp))


def srgb(img) -> np.ndarray:
    """Linear [0, 1] → sRGB-encoded 8-bit (IEC 61966-2-1)."""
    x = np.clip(np.nan_to_num(np.asarray(img, np.float64)), 0.0, 1.0)
    y = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.round(y * 255).astype(np.uint8)


def write_strip(case, images: dict, out: Path) -> str:
    """Rows: one per method (ours | reference | |ours − ref|·ERROR_GAIN), the method's
    name in the top-left corner; returns the PNG's name."""
    from PIL import Image, ImageDraw
    ref = images["reference"]
    rows = [(method, np.concatenate([srgb(img), srgb(ref), srgb(np.abs(img - ref) * ERROR_GAIN)],
                                    axis=1))
            for method, img in images.items() if method != "reference"]
    strip = Image.fromarray(np.concatenate([r for _, r in rows] or [srgb(ref)], axis=0))
    draw = ImageDraw.Draw(strip)
    for i, (method, _) in enumerate(rows):
        draw.text((4, 4 + i * ref.shape[0]), method, fill=(255, 255, 0))
    name = f"strip_{'_'.join(case)}.png"
    strip.save(out / name)
    return name


def write_overview(strips: dict, light: str, out: Path) -> str:
    """One row per case (figure, material) under ``light``: the seed as shipped, the
    default and the reference side by side, at half size, exposure ×OVERVIEW_EXPOSURE."""
    from PIL import Image, ImageDraw
    gain = OVERVIEW_EXPOSURE.get(light, 1.0)
    rows, labels = [], []
    for case, images in sorted(strips.items()):
        cols = [images[m] for m in OVERVIEW_METHODS if m in images]
        row = np.concatenate([srgb(c[::2, ::2] * gain) for c in cols], axis=1)
        rows.append(row)
        labels.append(f"{case[0]} {case[2]}")
    img = Image.fromarray(np.concatenate(rows, axis=0))
    draw = ImageDraw.Draw(img)
    h, w = rows[0].shape[0], rows[0].shape[1] // len(OVERVIEW_METHODS)
    for i, label in enumerate(labels):
        draw.text((4, 4 + i * h), label, fill=(255, 255, 0))
    for j, m in enumerate(OVERVIEW_METHODS):
        draw.text((4 + j * w, h - 14), m, fill=(255, 255, 255))
    name = f"overview_{light}.png"
    img.save(out / name)
    return name


def figure_markdown(records, strip_names, spp: int) -> str:
    lines = ["# Figures at user sizes against Mitsuba\n",
             (f"Bunny 10 cm, dragon 15 cm (largest extent), authored as users do (σ per mm, "
              f"ior 1.3, diffuseColor 0.8); 256², ours at 2² samples/pixel; reference "
              f"Mitsuba volpathmis ≥{spp} spp, index-matched null boundary, isotropic phase. "
              "relMSE is noise-corrected (minus the reference's own estimated relMSE); "
              f"binned: over {BIN_PX}×{BIN_PX}-pixel block means; object: over our covered "
              "pixels only; ratio: Σours/Σref per channel.\n"),
             ("| figure | light | material | method | relMSE | binned relMSE | relMSE object "
              "| HDR-FLIP | Σours/Σref (R/G/B) | ms/frame | ref noise |"), "|---" * 11 + "|"]
    for r in records:
        key = f"| {r['figure']} | {r['light']} | {r['material']} | {r['method']} |"
        if "error" in r:
            lines.append(f"{key} — | — | — | — | — | — | {r['error']} |")
            continue
        lines.append(f"{key} {r['relmse']:.4f} | {r['relmse_binned']:.4f} | "
                     f"{r.get('relmse_object', float('nan')):.4f} | {r['flip']:.4f} | "
                     + "/".join(f"{v:.2f}" for v in r["mean_ratio"])
                     + f" | {r['ms_per_frame']:.1f} | {r['noise_relmse']:.1e} |")
    lines += ["", ("Strips: one row per method: ours | reference | |ours − reference|"
                   f"×{ERROR_GAIN:g} (sRGB, clamped)."), ""]
    lines += [f"![{n}]({n})" for n in strip_names]
    return "\n".join(lines) + "\n"


def figure_summary(records) -> str:
    """One row per case, back-lit first: the default beside the seed, direct light and
    the best other method (the docs page's table)."""
    cases = {}
    for r in records:
        if "error" not in r:
            cases.setdefault((r["figure"], r["light"], r["material"]), {})[r["method"]] = r
    lines = [("| figure, light, material (ref spp) | **default** relMSE (object) | default binned "
              "| default Σours/Σref R/G/B | default ms moving / static | seed relMSE (object) "
              "| seed Σ ratio | direct-only relMSE (object) | best alternative |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for (figure, light, material), m in sorted(cases.items(), key=_summary_order):
        d = m.get("default")
        if d is None:
            continue
        low, high = RATIO_BARS.get(light, (0.0, float("inf")))
        miss = " ✗" if any(not low <= v <= high for v in d["mean_ratio"]) else ""
        others = [r for name, r in m.items() if name not in PLAN_METHODS]
        best = min(others, key=lambda r: r["relmse"], default=None)
        lines.append(
            f"| {figure} {light} {material} ({d['reference_spp']}) | **{_scored(d)}**{miss} | "
            f"{d['relmse_binned']:.4f} | {_ratios(d)} | {d['ms_per_frame']:.0f} / "
            f"{d['ms_static']:.0f} | {_scored(m.get('seed'))} | {_ratios(m.get('seed'))} | "
            f"{_scored(m.get('direct'))} | "
            + (f"{best['method']} {best['relmse']:.4f} |" if best else "— |"))
    return "\n".join(lines)


def _summary_order(item):
    (figure, light, material), _ = item
    return (-LIGHT_ANGLES.get(light, 0.0), figure,
            MATERIALS.index(material) if material in MATERIALS else len(MATERIALS))


def _scored(r) -> str:
    return "—" if r is None else f"{r['relmse']:.4f} ({r.get('relmse_object', float('nan')):.3f})"


def _ratios(r) -> str:
    return "—" if r is None else "/".join(f"{v:.2f}" for v in r["mean_ratio"])
