"""``hdjade bench plan``: the per-prim translucency plan against the most accurate tier, on
the crowd of 400 prims, the accuracy suite and the scanned figures (``--figures``), with
the oracle (``--oracle``) and the error model's calibration (``--calibrate``).

Ratios come from one process and one warm context. Protocol and figures:
docs/benchmarks.md."""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

from ..settings import QUALITY_PRESETS, RenderSettings

PLAN_METHODS = {"final": {"quality": "final"}, "auto": {}, "draft": {"quality": "draft"}}
# what any plan could choose per case: every tier forced, and the vertex tier without its
# bounce (the cheapest choices the plan has); the oracle is the fastest within budget
ORACLE_METHODS = {**{f"tier={t}": {"translucency_tier": t}
                     for t in ("opaque", "transmission", "walk")},
                  "vertex,no bounce": {"quality": "final", "tsm_glow_bounce": False}}


def run_crowd(count: int = 400, size: int = 512, frames: int = 4,
              pixel_samples: int = 2) -> dict:
    from ..render.renderer import Renderer
    from .accuracy import plan_tiers
    from .crowd import crowd_snapshot
    from .speed import _frame_snapshot
    snap, cam = crowd_snapshot(count)
    base = RenderSettings(width=size, height=size, pixel_samples=pixel_samples)
    variants = {"auto": base, "final": base.replace(quality="final")}
    owner = Renderer(base)
    renderers = {k: Renderer(st, ctx=owner.ctx) for k, st in variants.items()}
    out = {"prims": count, "size": size, "frames": frames, "modes": {}}
    try:
        walls = {k: {"moving light": [], "static": []} for k in renderers}
        tiers = {}
        for k, r in renderers.items():
            f = r.render(_frame_snapshot(snap, -1, True), cam)
            tiers[k] = plan_tiers(f.stats)
        for regime, moving in (("moving light", True), ("static", False)):
            for i in range(frames):
                s = _frame_snapshot(snap, i if moving else frames, moving)
                for k, r in renderers.items():
                    t0 = time.perf_counter()
                    r.render(s, cam)
                    walls[k][regime].append((time.perf_counter() - t0) * 1e3)
        for k in renderers:
            m = {g: round(statistics.median(v), 1) for g, v in walls[k].items()}
            m["moving / static"] = round(m["moving light"] / m["static"], 3)
            m["tiers"] = tiers[k]
            out["modes"][k] = m
    finally:
        for r in renderers.values():
            r.close()
        owner.close()
    return out


def run_calibration(radii_mm=(8, 15, 60), presets=("skin1", "ketchup", "marble"),
                    angles=(30.0, 100.0, 150.0), width: int = 96,
                    budget: float = QUALITY_PRESETS["auto"]) -> dict:
    """The error model against measurement: spheres of each radius × medium × light angle,
    the opaque and transmission tiers' relMSE and light share against the vertex tier's
    image, beside the plan's estimates. ``unsafe``: cases the estimate passes at
    ``budget`` (relMSE ≤ budget, share ≤ √(2·budget)) that measure over it."""
    import itertools

    import trimesh

    from ..gl.context import create_context
    from ..reference.metrics import mean_ratio, relmse
    from ..render.renderer import Renderer
    from . import scenes as S
    mesh = S.triangle_mesh("/World/s", trimesh.creation.icosphere(subdivisions=4))
    cam = S.camera()
    ctx = create_context()
    rows = []
    energy = (2.0 * budget) ** 0.5
    try:
        for r_mm, preset, angle in itertools.product(radii_mm, presets, angles):
            snap = S.suite_snapshot(S.SuiteScene("s", mesh, cam, float(r_mm)),
                                    S.light_towards(angle), S.translucent_material(preset))
            images = {}
            for tier in ("opaque", "transmission", "vertex"):
                st = RenderSettings(width=width, height=width, pixel_samples=1,
                                    translucency_tier=tier)
                with Renderer(st, ctx=ctx) as r:
                    f = r.render(snap, cam, aovs=("color",))
                images[tier] = f["color"]
                if tier == "vertex":
                    est = f.stats["plans"]["/World/s"]["estimates"]
            ref = images["vertex"]
            mask = ref[..., 3] > 0.5
            row = {"case": f"{2 * r_mm} mm {preset} {angle:g}°"}
            for tier in ("opaque", "transmission"):
                meas = relmse(images[tier][..., :3], ref[..., :3], mask)
                share = max(abs(1.0 - x) for x in mean_ratio(images[tier][..., :3],
                                                               ref[..., :3], mask))
                passes = est[tier] <= budget and est[f"{tier}_energy"] <= energy
                row[tier] = {"estimate": round(est[tier], 5), "measured": round(meas, 5),
                             "energy_estimate": round(est[f"{tier}_energy"], 4),
                             "energy_measured": round(share, 4), "passes": passes,
                             "unsafe": passes and (meas > budget or share > energy)}
            rows.append(row)
    finally:
        ctx.release()
    unsafe = sum(r[t]["unsafe"] for r in rows for t in ("opaque", "transmission"))
    return {"budget": budget, "cases": rows, "unsafe": unsafe,
            "passed": sum(r[t]["passes"] for r in rows for t in ("opaque", "transmission"))}


def format_calibration(c: dict) -> str:
    lines = [(f"error model vs measurement (budget {c['budget']}): {c['passed']} tier choices "
              f"pass, {c['unsafe']} of them measure over the budget"), "",
             ("| case | opaque relMSE est / meas | light share est / meas | transmission relMSE "
              "est / meas | light share est / meas |"), "|---|---|---|---|---|"]
    for r in c["cases"]:
        o, t = r["opaque"], r["transmission"]
        lines.append(f"| {r['case']} | {o['estimate']} / {o['measured']} | "
                     f"{o['energy_estimate']} / {o['energy_measured']} | {t['estimate']} / "
                     f"{t['measured']} | {t['energy_estimate']} / {t['energy_measured']} |")
    return "\n".join(lines)


def run_figure_speed(frames: int = 5, cases=None) -> dict:
    """Every figure case (bench/figures.py) with ``quality=final`` and ``auto``: warm
    StageRenderers on one context, the light nudged before each frame (every
    light-dependent pass redone), the two interleaved, medians; the image difference of
    auto against final (relMSE, light share) and auto's plan. No reference needed."""
    from ..api import StageRenderer
    from ..gl.context import create_context
    from ..reference.metrics import mean_ratio, relmse
    from .accuracy import FIGURE_PIXEL_SAMPLES, _nudge_light
    from .figures import CAMERA_PATH, IMAGE_SIZE, all_cases, figure_case
    base = RenderSettings(width=IMAGE_SIZE, height=IMAGE_SIZE,
                          pixel_samples=FIGURE_PIXEL_SAMPLES)
    ctx = create_context()
    rows = []
    try:
        for case in cases or all_cases():
            path = figure_case(*case)[0]
            rs = {q: StageRenderer(str(path), CAMERA_PATH, base.replace(quality=q), ctx=ctx)
                  for q in ("final", "auto")}
            try:
                images = {q: r.render(aovs=("color",)) for q, r in rs.items()}
                times = {q: [] for q in rs}
                for _ in range(frames):
                    for q, r in rs.items():
                        _nudge_light(r.stage)
                        t0 = time.perf_counter()
                        r.render(aovs=("color",))
                        times[q].append((time.perf_counter() - t0) * 1e3)
            finally:
                for r in rs.values():
                    r.close()
            f, a = images["final"]["color"], images["auto"]["color"]
            mask = f[..., 3] > 0.5
            plan = next(iter(images["auto"].stats["plans"].values()))
            ms = {q: statistics.median(v) for q, v in times.items()}
            rows.append({"case": "/".join(case), "ms_final": round(ms["final"], 1),
                         "ms_auto": round(ms["auto"], 1),
                         "ratio": round(ms["auto"] / ms["final"], 3),
                         "relmse_auto_vs_final": round(relmse(a[..., :3], f[..., :3], mask), 6),
                         "light": [round(x, 3) for x in mean_ratio(a[..., :3], f[..., :3], mask)],
                         "tier": plan["tier"], "bounce": plan["bounce"]})
    finally:
        ctx.release()
    return {"cases": rows, "median_ratio": round(statistics.median(r["ratio"] for r in rows), 3)}


def format_figure_speed(r: dict) -> str:
    lines = [f"figures, auto vs final, moving light: median ms ratio {r['median_ratio']}", "",
             "| case | ms final | ms auto | ratio | relMSE auto vs final | light share | tier | bounce |",
             "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {c['case']} | {c['ms_final']} | {c['ms_auto']} | {c['ratio']} | "
              f"{c['relmse_auto_vs_final']} | {'/'.join(str(x) for x in c['light'])} | "
              f"{c['tier']} | {c['bounce']} |" for c in r["cases"]]
    return "\n".join(lines)


def summarize(records: list[dict], key=("scene", "light", "material"),
              budget: float = QUALITY_PRESETS["auto"]) -> dict:
    """Per case auto vs final: within budget?, ms ratio; the share and the median. With
    the ORACLE_METHODS rendered too: the oracle, the fastest method (auto, draft and
    those included) measured within the budget of final, and its median ms ratio: what a
    plan that knew each case's error could reach (optimistic: the least of noisy ms)."""
    cases: dict[tuple, dict] = {}
    for r in records:
        if r.get("relmse") is None:
            continue
        cases.setdefault(tuple(r[k] for k in key), {})[r["method"]] = r
    rows, within, ratios = [], 0, []
    for case, m in sorted(cases.items()):
        if "auto" not in m or "final" not in m:
            continue
        a, f = m["auto"], m["final"]
        ok = a["relmse"] <= f["relmse"] + budget
        within += ok
        ratio = a["ms_per_frame"] / max(f["ms_per_frame"], 1e-9)
        ratios.append(ratio)
        fits = [(r["ms_per_frame"], name) for name, r in m.items()
                if r["relmse"] <= f["relmse"] + budget]
        oracle_ms, oracle = min(fits)
        rows.append({"case": "/".join(case), "relmse_final": round(f["relmse"], 5),
                     "relmse_auto": round(a["relmse"], 5),
                     "relmse_draft": round(m["draft"]["relmse"], 5) if "draft" in m else None,
                     "ms_final": f["ms_per_frame"], "ms_auto": a["ms_per_frame"],
                     "ms_ratio": round(ratio, 3), "within_budget": bool(ok),
                     "tiers": a.get("tiers"), "oracle": oracle,
                     "oracle_ms_ratio": round(oracle_ms / max(f["ms_per_frame"], 1e-9), 3)})
    def median(k):
        return round(statistics.median(r[k] for r in rows), 3) if rows else None
    return {"cases": rows, "within_budget": within, "of": len(rows),
            "median_ms_ratio": median("ms_ratio"),
            "median_oracle_ms_ratio": median("oracle_ms_ratio")}


def run_plan_bench(out: Path, suite: str = "quick", figures: bool = False, spp=(4096,),
                   crowd: int = 400, size: int = 512, frames: int = 4,
                   log=lambda m: None, oracle: bool = False) -> dict:
    from .accuracy import SuiteConfig, run_figures, run_suite
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    if crowd:
        log(f"crowd: {crowd} prims at {size}²")
        result["crowd"] = run_crowd(crowd, size, frames)
    if suite == "none":
        (out / "plan.json").write_text(json.dumps(result, indent=1, default=float))
        return result
    methods = {**PLAN_METHODS, **(ORACLE_METHODS if oracle else {})}
    config = SuiteConfig.quick() if suite == "quick" else SuiteConfig.full()
    config = SuiteConfig(config.scenes, config.lights, config.materials, config.width,
                         config.spp, config.pixel_samples, methods, config.assets,
                         config.asset_lights, config.asset_materials)
    records = run_suite(config, out / "suite", log=log)
    result["suite"] = summarize(records)
    if figures:
        from .accuracy import FIGURE_METHODS
        recs = run_figures(out / "figures", spp=spp, allow_render=False,
                           methods={k: (v, FIGURE_METHODS["default"][1])
                                    for k, v in methods.items()},
                           log=log)
        result["figures"] = summarize(recs, key=("figure", "light", "material"))
    (out / "plan.json").write_text(json.dumps(result, indent=1, default=float))
    return result


def format_plan(result: dict) -> str:
    lines = []
    c = result.get("crowd")
    if c:
        lines += [(f"crowd: {c['prims']} separate prims, {c['size']}², medians of "
                   f"{c['frames']} frames"), "",
                  "| quality | moving light ms | static ms | moving / static | tiers |",
                  "|---|---|---|---|---|"]
        lines += [f"| {k} | {m['moving light']} | {m['static']} | {m['moving / static']} | "
                  f"{m['tiers']} |" for k, m in c["modes"].items()]
        lines.append("")
    for part in ("suite", "figures"):
        s = result.get(part)
        if not s:
            continue
        lines += [(f"{part}: auto within its budget of final in {s['within_budget']} of "
                   f"{s['of']} cases; median ms auto/final {s['median_ms_ratio']}; the "
                   f"oracle (fastest rendered method within budget) "
                   f"{s['median_oracle_ms_ratio']}"), "",
                  ("| case | relMSE final | auto | draft | ms final | ms auto | ratio | oracle | "
                   "oracle ratio |"), "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['case']} | {r['relmse_final']} | {r['relmse_auto']} | "
                  f"{r['relmse_draft']} | {r['ms_final']} | {r['ms_auto']} | {r['ms_ratio']} | "
                  f"{r['oracle']} | {r['oracle_ms_ratio']} |" for r in s["cases"]]
        lines.append("")
    return "\n".join(lines)


def _args(p):
    p.add_argument("--suite", choices=("quick", "full", "none"), default="quick")
    p.add_argument("--figures", action="store_true", help="the scanned figures too")
    p.add_argument("--spp", type=lambda v: tuple(int(x) for x in v.split(",")),
                   default=(4096,), help="--figures: reference spp, first cached wins")
    p.add_argument("--crowd", type=int, default=400, help="prims of the crowd (0: none)")
    p.add_argument("--size", type=int, default=512, help="crowd image side")
    p.add_argument("--frames", type=int, default=16, help="crowd frames per regime (medians)")
    p.add_argument("--out", type=Path, default=Path("bench_out/plan"))
    p.add_argument("--oracle", action="store_true",
                   help="render every forced tier and the vertex tier without its bounce "
                        "too, and report the fastest within budget per case (the oracle)")
    p.add_argument("--figure-speed", action="store_true",
                   help="instead: every figure case, auto against final (ms with the light "
                        "moving, the image difference); no reference needed")
    p.add_argument("--calibrate", action="store_true",
                   help="instead: the error model against measured tier differences on "
                        "spheres (16–120 mm; skin1, ketchup, marble; 30°, 100°, 150°)")


def _run(args) -> str:
    if args.figure_speed:
        result = run_figure_speed(max(args.frames // 3, 3))
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "figure_speed.json").write_text(json.dumps(result, indent=1))
        return format_figure_speed(result)
    if args.calibrate:
        result = run_calibration()
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "calibration.json").write_text(json.dumps(result, indent=1))
        return format_calibration(result)
    return format_plan(run_plan_bench(args.out, args.suite, args.figures, args.spp,
                                      args.crowd, args.size, args.frames,
                                      oracle=args.oracle))


# (name, help, add_arguments, run): registered by the bench CLI (delegate/cli/bench.py)
BENCH = ("plan", ("the per-prim translucency plan: auto vs final on the crowd, the suite "
                  "and the figures"), _args, _run)
