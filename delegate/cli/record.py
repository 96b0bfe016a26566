"""``hdjade record``: usdrecord's arguments and semantics (argument groups in functions)."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys

from ..record import RecordOptions, Recorder
from ..settings import MAX_IMAGE_SIDE, parse_set_args

log = logging.getLogger(__name__)


def add_input_args(p: argparse.ArgumentParser):
    p.add_argument("usdFilePath", help="USD file to render")
    p.add_argument("outputImagePath", help="EXR path; with --frames it needs one '#…' or "
                   "'#….#…' placeholder (out.####.exr → out.0001.exr)")
    p.add_argument("--sessionLayer", "-sl", help="a layer to use as the stage's session layer")
    p.add_argument("--mask", help="comma-separated prim paths to populate (stage mask)")


def add_camera_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("camera and image")
    g.add_argument("--camera", "-cam", help="camera prim path or name (default: main_cam, "
                   "else a 50 mm camera framing the stage)")
    g.add_argument("--imageWidth", "-w", type=int, default=960,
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
                   "(comma list; default 'proxy', as usdrecord)")
    g.add_argument("--complexity", "-c", default="low",
                   choices=("low", "medium", "high", "veryhigh"))
    g.add_argument("--disableCameraLight", action="store_true",
                   help="no headlight for stages without lights")
    g.add_argument("--aovs", default="color", help="comma list of AOVs: color, direct, "
                   "translucency, thickness, depth, normal, primId")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="render setting override, e.g. cubeFaceSize=32 (repeatable)")
    g.add_argument("--stats", metavar="FILE", help="write per-frame stats as JSON")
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


def options_from_args(a: argparse.Namespace) -> RecordOptions:
    purposes = ("default",) + tuple(x.strip() for x in a.purposes.split(",") if x.strip())
    return RecordOptions(
        usd_path=a.usdFilePath, output_pattern=a.outputImagePath, camera=a.camera,
        frames=a.frames, default_time=a.defaultTime, width=a.imageWidth, height=a.imageHeight,
        purposes=purposes, complexity=a.complexity, render_settings_prim=a.renderSettingsPrimPath,
        mask=tuple(m.strip() for m in (a.mask or "").split(",") if m.strip()),
        session_layer=a.sessionLayer, disable_camera_light=a.disableCameraLight,
        aovs=tuple(x.strip() for x in a.aovs.split(",") if x.strip()),
        settings=tuple(parse_set_args(a.set).items()))


def run_record(a: argparse.Namespace) -> int:
    options = options_from_args(a)
    frames_stats = []
    with Recorder(options, profile=bool(a.stats)) as recorder:
        times = recorder.times()
        for stats in _progress(recorder.record(times), len(times)):
            frames_stats.append(stats)
            if a.stats:
                _write_stats(a.stats, frames_stats)
    return 0


def _progress(frames, count: int):
    if count < 2:
        return frames
    from tqdm import tqdm
    return tqdm(frames, total=count, unit="frame", file=sys.stderr, disable=None)


def _write_stats(path: str, frames: list[dict]):
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump({"frames": frames}, f, indent=1)
    os.replace(tmp, path)
