"""``hdjade bench speed`` rows on where a frame's time goes: the plain direct-light pass
against pyrender at equal work, the time outside the GL passes of a 512² default frame,
and 8 distant lights against 1. Modes run frame by frame interleaved on one context;
medians over frames. Figures: docs/benchmarks.md."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from ..settings import RenderSettings
from ..snapshot import LightType
from .speed import _turned, asset_mesh, asset_stage

GL_PASSES = ("shadow", "thickness_peel", "accumulate", "sh_project", "forward", "resolve",
             "readback")


def _measure(modes: dict, frames: int) -> dict:
    """``modes``: name → (render callable taking the frame index). Wall medians from an
    unprofiled round, pass medians and the outside-GL share from a profiled one."""
    walls = {n: [] for n in modes}
    for i in range(-1, frames):                     # frame -1 warms programs and caches
        for name, (render, _) in modes.items():
            t0 = time.perf_counter()
            render(i, False)
            if i >= 0:
                walls[name].append((time.perf_counter() - t0) * 1e3)
    out = {}
    profiled = {n: {"wall": [], "gl": [], "passes": {}} for n in modes}
    for i in range(frames):
        for name, (render, _) in modes.items():
            t0 = time.perf_counter()
            frame = render(frames + i, True)
            p = profiled[name]
            if frame is None:
                continue
            p["wall"].append((time.perf_counter() - t0) * 1e3)
            gpu = frame.stats.get("gpu_ms", {})
            p["gl"].append(sum(gpu.get(k, 0.0) for k in GL_PASSES))
            for k, v in gpu.items():
                p["passes"].setdefault(k, []).append(v)
    for name, (_, meta) in modes.items():
        p = profiled[name]
        row = {"wall_ms": round(statistics.median(walls[name]), 2), **meta}
        if p["wall"]:
            outside = [w - g for w, g in zip(p["wall"], p["gl"])]
            row.update(profiled_wall_ms=round(statistics.median(p["wall"]), 2),
                       outside_gl_ms=round(statistics.median(outside), 2),
                       outside_gl_share=round(statistics.median(
                           [o / w for o, w in zip(outside, p["wall"])]), 3),
                       gpu_ms={k: round(statistics.median(v), 2) for k, v in p["passes"].items()})
        out[name] = row
    return out


def _renderer_mode(renderer, snapshot_of, camera, aovs=("color",), half=False):
    def render(i, profile):
        renderer.param.profile = profile
        with renderer.ctx:        # make ours current (pyrender switches to its own)
            return renderer.render(snapshot_of(i), camera, aovs=aovs, half=half)
    return render


def _eight_lights(snapshot):
    base = snapshot.lights[0]
    return replace(snapshot, lights=tuple(
        replace(_turned(base, 45.0 * k), prim_path=f"/World/light_{k}",
                irradiance=tuple(np.asarray(base.irradiance) / 8.0)) for k in range(8)))


def _moving(snapshot, i: int, count: int):
    """The first ``count`` distant lights turned by i+1 degrees."""
    lights = tuple(_turned(light, i + 1)
                   if k < count and light.light_type == LightType.DISTANT else light
                   for k, light in enumerate(snapshot.lights))
    return replace(snapshot, lights=lights)


def run_frame_cost_bench(asset: str = "bunny", size: int = 512, frames: int = 7,
                         pixel_samples: int = 1) -> dict:
    from ..gl.context import describe
    from ..render.renderer import Renderer
    from ..usd.camera import find_camera
    from ..usd.scene_delegate import UsdSceneDelegate
    stage, triangles = asset_stage(asset)
    plain = RenderSettings(width=size, height=size, pixel_samples=1, translucency=False)
    default = RenderSettings(width=size, height=size)
    bench = RenderSettings(width=size, height=size, pixel_samples=pixel_samples)
    delegate = UsdSceneDelegate(stage, default, f"<{asset}>")
    snapshot, _ = delegate.sync(0.0)
    camera = find_camera(stage, "/World/main_cam", default, 0.0)
    unshadowed = replace(snapshot, lights=tuple(replace(light, shadow=False)
                                                for light in snapshot.lights))
    eight = _eight_lights(snapshot)
    owner = Renderer(default)
    made = [owner]

    def renderer(settings):
        with owner.ctx:
            r = Renderer(settings, ctx=owner.ctx)
        made.append(r)
        return r
    results = {"asset": asset, "triangles": triangles, "size": size, "frames": frames,
               "pixel_samples": pixel_samples, "device": describe(owner.ctx)}
    baseline = None
    try:
        plain_r, default_r, one_r, eight_r, all_r = (renderer(s) for s in
                                                     (plain, default, bench, bench, bench))
        plain_modes = {"hdJade plain pass": (_renderer_mode(plain_r, lambda i: unshadowed,
                                                            camera), {})}
        reason, baseline = _add_pyrender(plain_modes, asset, camera, snapshot, size)
        results["plain"] = _measure(plain_modes, frames)
        results["pyrender"] = reason or "ok"
        results["default"] = _measure({
            "default frame, static": (_renderer_mode(owner, lambda i: snapshot, camera,
                                                     half=True), {}),
            "default frame, moving light": (_renderer_mode(
                default_r, lambda i: _moving(snapshot, i, 1), camera, half=True), {}),
        }, frames)
        results["lights"] = _measure({
            "1 light, moving": (_renderer_mode(one_r, lambda i: _moving(snapshot, i, 1),
                                               camera), {}),
            "8 lights, 1 moving": (_renderer_mode(eight_r, lambda i: _moving(eight, i, 1),
                                                  camera), {}),
            "8 lights, all moving": (_renderer_mode(all_r, lambda i: _moving(eight, i, 8),
                                                    camera), {}),
        }, frames)
        results["shadow_proxy"] = _shadow_proxy_rows(renderer, bench, snapshot, camera, frames)
    finally:
        for r in reversed(made[1:]):
            with owner.ctx:
                r.close()
        owner.ctx.__enter__()     # current while the owner releases it
        delegate.close()
        if baseline is not None:
            baseline.close()
    return _ratios(results)


def _shadow_proxy_rows(renderer, settings, snapshot, camera, frames: int) -> dict:
    """The decimated shadow proxy where a 512² shadow map's footprint allows it, against
    full-resolution casters: time (moving light) and the error it adds to the frame."""
    st = replace(settings, shadow_map_size=512)
    with_proxy, without = renderer(st), renderer(replace(st, shadow_proxy_triangles=0))
    rows = _measure({
        "shadow proxy": (_renderer_mode(with_proxy, lambda i: _moving(snapshot, i, 1), camera), {}),
        "full-resolution casters": (_renderer_mode(without, lambda i: _moving(snapshot, i, 1),
                                                   camera), {})}, frames)
    aovs = ("color", "thickness")
    with with_proxy.ctx:
        a = with_proxy.render(snapshot, camera, aovs=aovs)
        b = without.render(snapshot, camera, aovs=aovs)
    ref, got = b["color"][..., :3], a["color"][..., :3]
    covered = b["color"][..., 3] > 0
    rows["error"] = {
        "proxy_tiles": a.stats["shadow_proxy_tiles"],
        "relmse": float(np.mean(((got - ref) ** 2 / (ref ** 2 + 0.01))[covered])),
        "mean_abs": float(np.abs(got - ref)[covered].mean()),
        "max_abs": float(np.abs(got - ref).max()),
        "thickness_max_abs": float(np.abs(a["thickness"] - b["thickness"]).max()),
        "thickness_p99": float(np.percentile(np.abs(a["thickness"] - b["thickness"])[covered], 99)),
        "proxy_triangles": st.shadow_proxy_triangles}
    return rows


def _add_pyrender(modes: dict, asset, camera, snapshot, size):
    """Adds the pyrender mode; (reason it cannot run or None, the PyrenderFrame)."""
    from .pyrender_baseline import PyrenderFrame, unavailable
    reason = unavailable()
    if reason is not None:
        return reason, None
    light = snapshot.lights[0]
    frame = PyrenderFrame(asset_mesh(asset), camera, light.to_light,
                          float(np.mean(light.irradiance)), size)

    def render(i, profile):
        if not profile:
            frame.render()
    modes["pyrender (1 sample)"] = (render, {})
    return None, frame


def _ratios(results: dict) -> dict:
    plain = results["plain"]
    if "pyrender (1 sample)" in plain:
        results["plain_vs_pyrender"] = round(plain["hdJade plain pass"]["wall_ms"] /
                                             plain["pyrender (1 sample)"]["wall_ms"], 3)
    lights = results["lights"]
    one = lights["1 light, moving"]["wall_ms"]
    for row in lights.values():
        row["ratio_vs_one_light"] = round(row["wall_ms"] / one, 3)
    return results


def format_frame_cost(r: dict) -> str:
    lines = [(f"frame cost: {r['asset']} ({r['triangles']} triangles), {r['size']}², "
              f"{r['frames']} frames, {r['device']}"), "",
             "| row | ms/frame (wall) | ratio | outside GL passes |", "|---|---|---|---|"]
    plain = r["plain"]
    ours = plain["hdJade plain pass"]
    ratio = f"{r['plain_vs_pyrender']:.2f} × pyrender" if "plain_vs_pyrender" in r \
        else f"pyrender: {r['pyrender']}"
    lines.append(f"| plain direct pass, 1 sample, no shadow | {ours['wall_ms']:.1f} | {ratio} | "
                 f"{ours.get('outside_gl_share', 0) * 100:.0f}% |")
    if "pyrender (1 sample)" in plain:
        lines.append(f"| pyrender, same work | {plain['pyrender (1 sample)']['wall_ms']:.1f} | 1.00 | – |")
    for name, row in r["default"].items():
        lines.append(f"| {name} (2² samples, translucency) | {row['wall_ms']:.1f} | – | "
                     f"{row['outside_gl_share'] * 100:.0f}% ({row['outside_gl_ms']:.1f} ms) |")
    for name, row in r["lights"].items():
        lines.append(f"| {name} ({r['pixel_samples']}² samples) | {row['wall_ms']:.1f} | "
                     f"{row['ratio_vs_one_light']:.2f} × 1 light | "
                     f"{row['outside_gl_share'] * 100:.0f}% |")
    sp = r.get("shadow_proxy")
    if sp:
        e = sp["error"]
        for name in ("shadow proxy", "full-resolution casters"):
            row = sp[name]
            lines.append(f"| {name} ({e['proxy_triangles']} tri proxy, 512² shadow map, moving light) | "
                         f"{row['wall_ms']:.1f} | shadow {row['gpu_ms'].get('shadow', 0):.1f} ms | "
                         f"{row['outside_gl_share'] * 100:.0f}% |")
        lines += ["", (f"shadow proxy error vs full casters: colour relMSE {e['relmse']:.2e}, "
                       f"mean |Δ| {e['mean_abs']:.2e}, max |Δ| {e['max_abs']:.3f}; thickness p99 "
                       f"|Δ| {e['thickness_p99']:.4f}, max {e['thickness_max_abs']:.3f} "
                       "(scene units)")]
    return "\n".join(lines)
