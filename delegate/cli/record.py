"""``hdjade record``: usdrecord's arguments and semantics (argument groups in functions)."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time

from ..errors import SettingsError
from ..record import Recorder, RecordOptions, time_label
from ..settings import MAX_IMAGE_SIDE, parse_set_args

PURPOSES = ("default", "render", "proxy", "guide")     # UsdGeom's purpose tokens

log = logging.getLogger(__name__)


def add_input_args(p: argparse.ArgumentParser):
    p.add_argument("usdFilePath", help="USD file to render")
    p.add_argument("outputImagePath", help="image path; the extension picks the format: .exr "
                   "(linear, all AOVs), .png/.jpg/.tif (8-bit sRGB, color only); with --frames "
                   "it needs one '#…' or '#….#…' placeholder (out.####.exr → out.0001.exr)")
    p.add_argument("--sessionLayer", "-sl", help="a layer to use as the stage's session layer")
    p.add_argument("--mask", help="comma-separated prim paths to populate (stage mask)")


def add_camera_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("camera and image")
    g.add_argument("--camera", "-cam", help="camera prim path or name (default: main_cam, "
                   "else a 50 mm camera framing the stage)")
    g.add_argument("--imageWidth", "-w", type=int,
                   help="image width (960). Any size up to the EXR format's limit, "
                   f"{MAX_IMAGE_SIDE:,} px a side: frames beyond one render target render in "
                   "tiles, frames beyond 256 MiB stream to the file band by band (16384² "
                   "renders in < 1.5 GB); a frame that still needs more memory than the "
                   "machine has stops with the figure it would need")
    g.add_argument("--imageHeight", type=int, help="image height (default: camera aspect; "
                   "the same limit)")
    g.add_argument("--renderSettingsPrimPath", "-rs", help="UsdRender.Settings prim "
                   "(resolution, camera, products)")


def add_time_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("time")
    g.add_argument("--frames", "-f", help="frame spec: 1:10, 1:10x2, 10:1, comma lists")
    g.add_argument("--defaultTime", "-d", action="store_true",
                   help="render at USD's default time instead of the earliest time code")


def add_render_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("rendering")
    g.add_argument("--purposes", default="proxy", help="purposes drawn besides 'default' "
                   f"(comma list of {', '.join(PURPOSES)}; default 'proxy', as usdrecord)")
    g.add_argument("--complexity", "-c", default="low",
                   choices=("low", "medium", "high", "veryhigh"))
    g.add_argument("--disableCameraLight", action="store_true",
                   help="no headlight for stages without lights")
    g.add_argument("--aovs", default="color", help="comma list of AOVs: color, direct, "
                   "translucency, thickness, depth, normal, primId")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="render setting override, e.g. cubeFaceSize=32 (repeatable)")
    g.add_argument("--stats", metavar="FILE", help="write per-frame stats as JSON")
    g.add_argument("--strict", action="store_true", help="fail (exit 1) on bad prims and on "
                   "empty images instead of warning")
    g.add_argument("--verbose", "-v", action="store_true", default=argparse.SUPPRESS,
                   help="debug logging and tracebacks (also accepted before 'record')")


def record_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog="hdjade record",
                                          description="Render a USD file to EXR frames.")
    add_input_args(p)
    add_camera_args(p)
    add_time_args(p)
    add_render_args(p)
    return p


def parse_purposes(text: str) -> tuple[str, ...]:
    """``default`` plus the comma list, each one of UsdGeom's purposes."""
    extra = tuple(x.strip() for x in text.split(",") if x.strip())
    bad = [x for x in extra if x not in PURPOSES]
    if bad:
        raise SettingsError(f"--purposes: unknown purpose {bad[0]!r} (known: {', '.join(PURPOSES)})")
    return ("default",) + tuple(x for x in dict.fromkeys(extra) if x != "default")


def options_from_args(a: argparse.Namespace) -> RecordOptions:
    purposes = parse_purposes(a.purposes)
    settings = parse_set_args(a.set)
    if getattr(a, "strict", False):
        settings["strict"] = "1"
    return RecordOptions(
        usd_path=a.usdFilePath, output_pattern=a.outputImagePath, camera=a.camera,
        frames=a.frames, default_time=a.defaultTime, width=a.imageWidth, height=a.imageHeight,
        purposes=purposes, complexity=a.complexity, render_settings_prim=a.renderSettingsPrimPath,
        mask=tuple(m.strip() for m in (a.mask or "").split(",") if m.strip()),
        session_layer=a.sessionLayer, disable_camera_light=a.disableCameraLight,
        aovs=tuple(x.strip() for x in a.aovs.split(",") if x.strip()),
        settings=tuple(settings.items()))


def run_record(a: argparse.Namespace) -> int:
    from ..io.images import check_output
    options = options_from_args(a)
    check_output(options.output_pattern, options.aovs)   # the folder too, before any frame
    frames_stats = []
    t0 = time.perf_counter()
    with Recorder(options, profile=bool(a.stats)) as recorder:
        times = recorder.times()
        terminal = sys.stderr.isatty()
        for i, stats in enumerate(_progress(recorder.record(times), len(times), terminal)):
            frames_stats.append(stats)
            if not terminal:
                _frame_line(i, len(times), times[i], stats)
            if a.stats:
                _write_stats(a.stats, frames_stats)
    _summary_line(frames_stats, time.perf_counter() - t0)
    return 0


def _progress(frames, count: int, terminal: bool):
    """A tqdm bar on a terminal for sequences; farm logs get one line per frame instead."""
    if count < 2 or not terminal:
        return frames
    from tqdm import tqdm
    return tqdm(frames, total=count, unit="frame", file=sys.stderr)


def _frame_line(index: int, count: int, time_code: float, stats: dict):
    when = time_label(time_code)
    print(f"hdjade: frame {index + 1}/{count} ({when}) → {stats['path']} "
          f"{stats['wall_ms'] / 1e3:.2f} s", file=sys.stderr, flush=True)


def _summary_line(frames: list[dict], seconds: float):
    if not frames:
        return
    per = sum(f["wall_ms"] for f in frames) / len(frames) / 1e3
    last = frames[-1]["path"]
    where = last if len(frames) == 1 else f"{os.path.dirname(last) or '.'}/"
    print(f"hdjade: wrote {len(frames)} frame{'s' * (len(frames) != 1)} in {seconds:.2f} s "
          f"({per:.2f} s/frame) → {where}", file=sys.stderr, flush=True)


def _write_stats(path: str, frames: list[dict]):
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump({"frames": frames}, f, indent=1)
    os.replace(tmp, path)
