"""``hdjade record``: usdrecord's arguments and semantics (argument groups in functions)."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time

from ..record import Recorder, time_label
from ..record_options import add_record_options, options_from_namespace

log = logging.getLogger(__name__)


def record_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog="hdjade record",
                                          description="Render a USD file to EXR frames.")
    p.add_argument("usdFilePath", help="USD file to render")
    p.add_argument("outputImagePath", help="image path; the extension picks the format: .exr "
                   "(linear, all AOVs), .png/.jpg/.tif (8-bit sRGB, color only); with --frames "
                   "it needs one '#…' or '#….#…' placeholder (out.####.exr → out.0001.exr)")
    add_record_options(p)
    g = p.add_argument_group("output")
    g.add_argument("--stats", metavar="FILE", help="write per-frame stats as JSON (tiles "
                   "of a frame drawn in tiles included)")
    g.add_argument("--verbose", "-v", action="store_true", default=argparse.SUPPRESS,
                   help="debug logging and tracebacks (also accepted before 'record')")
    return p


def options_from_args(a: argparse.Namespace):
    return options_from_namespace(a, a.usdFilePath, a.outputImagePath)


def run_record(a: argparse.Namespace) -> int:
    from ..io.images import check_output
    options = options_from_args(a)
    check_output(options.output_pattern, options.aovs)   # the folder too, before any frame
    frames_stats = []
    t0 = time.perf_counter()
    terminal = sys.stderr.isatty()
    tiles = TileProgress(terminal, a.stats, frames_stats)
    with Recorder(options, profile=bool(a.stats), progress=tiles) as recorder:
        times = recorder.times()
        tiles.bar_wanted = len(times) < 2       # sequences show frames, one frame its tiles
        for i, stats in enumerate(_progress(recorder.record(times), len(times), terminal)):
            tiles.close()
            frames_stats.append(stats)
            if not terminal:
                _frame_line(i, len(times), times[i], stats)
            if a.stats:
                _write_stats(a.stats, frames_stats)
    _summary_line(frames_stats, time.perf_counter() - t0)
    return 0


class TileProgress:
    """Tiles drawn of the frame in flight (``Recorder(progress=…)``): a bar on a terminal
    when one frame is recorded, and ``"current": {"tiles_done", "tiles_total"}`` in the
    ``--stats`` file, rewritten at most every STATS_EVERY_S while a big frame draws."""

    STATS_EVERY_S = 1.0

    def __init__(self, terminal: bool, stats_path: str | None, frames_stats: list):
        self.terminal, self.stats_path, self.frames_stats = terminal, stats_path, frames_stats
        self.bar_wanted, self.bar, self._next_write = False, None, 0.0

    def __call__(self, done: int, total: int) -> None:
        if total < 2:
            return
        if self.terminal and self.bar_wanted:
            if self.bar is None:
                from tqdm import tqdm
                self.bar = tqdm(total=total, unit="tile", file=sys.stderr)
            self.bar.update(done - self.bar.n)
        now = time.monotonic()
        if self.stats_path and (now >= self._next_write or done == total):
            self._next_write = now + self.STATS_EVERY_S
            _write_stats(self.stats_path, self.frames_stats,
                         {"tiles_done": done, "tiles_total": total})

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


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


def _write_stats(path: str, frames: list[dict], current: dict | None = None):
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump({"frames": frames, **({"current": current} if current else {})}, f, indent=1)
    os.replace(tmp, path)
