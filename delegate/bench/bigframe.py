"""Big frames: wall time and peak RSS of one default frame at 2048², 4096², 8192² (and
16384² on request), each in a fresh process (peak RSS is per process), written to EXR as
``hdjade record`` would (half, streamed above the frame budget).

``python -m delegate.bench.bigframe SIZE COUNT ASSET OUT.json`` renders a 256² warm-up then
COUNT frames of SIZE² and writes its measurement to OUT.json.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def measure(size: int, count: int, asset: str) -> dict:
    from ..api import StageRenderer
    from ..io.exr import write_exr
    from ..io.exr_stream import write_exr_bands
    from ..settings import RenderSettings
    from .speed import asset_stage
    stage, _ = asset_stage(asset)
    out = Path(tempfile.mkdtemp(prefix="hdjade-big-"))
    walls, tiles = [], 0
    with StageRenderer(stage, "/World/main_cam", RenderSettings(width=256, height=256)) as warm:
        warm.render(0.0, half=True)           # compiles, Mesa's shader cache, imports
    settings = RenderSettings(width=size, height=size)
    with StageRenderer(stage, "/World/main_cam", settings) as r:
        for i in range(count):
            t0 = time.perf_counter()
            path = out / f"f{i}.exr"
            if r.streams(0.0, ("color",), True):
                banded = r.render_bands(0.0, half=True)
                write_exr_bands(path, banded, {"color": 4})
                tiles = banded.stats["tiles"]
            else:
                frame = r.render(0.0, half=True)
                write_exr(path, frame)
                tiles = frame.stats["tiles"]
            walls.append(time.perf_counter() - t0)
            path.unlink()
    out.rmdir()
    return {"size": size, "frames": count, "seconds": round(sum(walls), 3), "tiles": tiles,
            "peak_rss_mb": round(peak_rss_bytes() / 2**20, 1)}


def peak_rss_bytes() -> int:
    """This process's peak resident set (VmHWM). Not ru_maxrss: Linux carries that across
    fork and exec, so a child would report its parent's peak."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def run_in_process(size: int, count: int, asset: str, timeout_s: float = 1800) -> dict:
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    with tempfile.TemporaryDirectory(prefix="hdjade_bigframe_") as tmp:
        out = Path(tmp) / "measure.json"
        p = subprocess.run([sys.executable, "-m", "delegate.bench.bigframe", str(size),
                            str(count), asset, str(out)], check=False, capture_output=True,
                           text=True, env=env, timeout=timeout_s)
        if p.returncode != 0 or not out.exists():
            return {"size": size, "frames": count,
                    "error": (p.stderr.strip().splitlines() or ["?"])[-1]}
        return json.loads(out.read_text())


def run_big_frames(asset: str = "bunny", huge: bool = False) -> dict:
    rows = {"2048 ×4": run_in_process(2048, 4, asset), "4096": run_in_process(4096, 1, asset),
            "8192": run_in_process(8192, 1, asset)}
    if huge:
        rows["16384"] = run_in_process(16384, 1, asset, timeout_s=3600)
    four, one = rows["2048 ×4"], rows["4096"]
    if "seconds" in four and "seconds" in one:
        rows["ratio_4096_vs_four_2048"] = round(one["seconds"] / four["seconds"], 3)
    return {"asset": asset, "rows": rows}


def format_big_frames(r: dict) -> str:
    lines = [(f"big default frames ({r['asset']}, 2² samples, translucency, half EXR "
              "written; one process each)"), "",
             "| frame | seconds | tiles | peak RSS |", "|---|---|---|---|"]
    for name, row in r["rows"].items():
        if not isinstance(row, dict):
            continue
        if "error" in row:
            lines.append(f"| {name}² | failed: {row['error']} | | |")
        else:
            lines.append(f"| {name}² | {row['seconds']:.2f} | {row['tiles']} | "
                         f"{row['peak_rss_mb']:.0f} MB |")
    if "ratio_4096_vs_four_2048" in r["rows"]:
        lines += ["", f"4096² = {r['rows']['ratio_4096_vs_four_2048']:.2f} × four 2048² frames"]
    return "\n".join(lines)


if __name__ == "__main__":
    Path(sys.argv[4]).write_text(json.dumps(measure(int(sys.argv[1]), int(sys.argv[2]),
                                                    sys.argv[3])))
