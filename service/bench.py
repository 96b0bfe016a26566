"""``hdjade bench service``: throughput of the queue against plain ``hdjade record``.

Renders the same animated translucent shot (``service/shot.py``) twice at ``size``²:
1. W concurrent ``hdjade record`` processes, each on a contiguous slice of the frames;
2. the embedded service (``hdjade serve --workers W``, warm workers) on one submitted job.
Reports frames per second of both, their ratio (goal ≥ 0.95), the submit-to-first-frame
latency and whether every service frame equals ``hdjade record``'s pixel for pixel.
Service times come from the state database (job ``created_at`` → frame ``finished_at``).
"""

from __future__ import annotations

import json
import logging
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)
GOAL_RATIO = 0.95


def run_service_bench(out_dir, workers: int = 2, frames: int = 48, size: int = 64,
                      chunk: int | None = None, repeats: int = 3) -> dict:
    """Run both sides ``repeats`` times, interleaved (this machine's noise is ±20 % per
    run), and return the medians plus every run (see the module docstring)."""
    from .shot import write_shot

    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    usd = write_shot(out / "bench_shot.usda", frames=frames)
    chunk = chunk or max(1, frames // (4 * workers))
    runs = []
    for r in range(repeats):
        record_s, render_s = _run_record(usd, out / f"record-{r}", workers, frames, size)
        timing = _run_service(usd, out, f"service-{r}", workers, frames, size, chunk)
        runs.append({"record_s": round(record_s, 3), "record_render_s": round(render_s, 3),
                     "service_s": round(timing["last_frame_s"], 3),
                     "first_frame_latency_s": round(timing["first_frame_s"], 3)})
    record_s = _median(r["record_s"] for r in runs)
    service_s = _median(r["service_s"] for r in runs)
    ratio = _median(r["record_s"] / r["service_s"] for r in runs)
    return {"workers": workers, "frames": frames, "size": size, "chunk": chunk,
            "repeats": repeats, "record_s": record_s, "record_fps": round(frames / record_s, 3),
            "record_render_s": _median(r["record_render_s"] for r in runs),
            "service_s": service_s, "service_fps": round(frames / service_s, 3),
            "ratio": round(ratio, 3), "goal": GOAL_RATIO, "meets_goal": ratio >= GOAL_RATIO,
            "first_frame_latency_s": _median(r["first_frame_latency_s"] for r in runs),
            "identical_frames": all(_identical(out / f"record-{r}", out / f"service-{r}", frames)
                                    for r in range(repeats)),
            "runs": runs}


def _median(values) -> float:
    return round(statistics.median(list(values)), 3)


def format_result(r: dict) -> str:
    return (f"service bench: {r['frames']} frames at {r['size']}², {r['workers']} workers, "
            f"chunks of {r['chunk']}, median of {r['repeats']} runs\n"
            f"  hdjade record ×{r['workers']}: {r['record_s']:.2f} s  {r['record_fps']:.2f} fps "
            f"(of which rendering {r['record_render_s']:.2f} s)\n"
            f"  queue:            {r['service_s']:.2f} s  {r['service_fps']:.2f} fps\n"
            f"  ratio {r['ratio']:.3f} (goal ≥ {r['goal']}: "
            f"{'met' if r['meets_goal'] else 'NOT met'}), submit → first frame "
            f"{r['first_frame_latency_s'] * 1000:.0f} ms, frames identical to record: "
            f"{r['identical_frames']}")


def _env() -> dict:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
    return env


def _run_record(usd: Path, folder: Path, workers: int, frames: int,
                size: int) -> tuple[float, float]:
    """(wall seconds of the W processes, longest per-process sum of frame times): the gap
    is interpreter start, imports, stage open and GL set-up, which warm workers skip."""
    folder.mkdir(parents=True, exist_ok=True)
    bounds = [round(i * frames / workers) for i in range(workers + 1)]
    stats = [folder / f"stats-{i}.json" for i in range(workers)]
    cmds = [[sys.executable, "-m", "delegate", "record", str(usd), str(folder / "f.####.exr"),
             "--frames", f"{bounds[i] + 1}:{bounds[i + 1]}", "-w", str(size),
             "--imageHeight", str(size), "--stats", str(stats[i])]
            for i in range(workers) if bounds[i + 1] > bounds[i]]
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE) for c in cmds]
    for p in procs:
        _, err = p.communicate()
        if p.returncode:
            raise RuntimeError(f"hdjade record failed: {err.decode(errors='replace')[-500:]}")
    wall = time.perf_counter() - t0
    render = max(sum(f["wall_ms"] for f in json.loads(p.read_text())["frames"]) / 1e3
                 for p in stats if p.exists())
    return wall, render


def _run_service(usd: Path, out: Path, name: str, workers: int, frames: int, size: int,
                 chunk: int) -> dict:
    from .client import Client

    port = _free_port()
    cmd = [sys.executable, "-m", "service", "serve", "--port", str(port), "--workers",
           str(workers), "--data-dir", str(out / f"{name}-data"), "--root", str(out),
           "--poll", "0.02"]
    with open(out / f"{name}.log", "wb") as logf:
        proc = subprocess.Popen(cmd, env=_env(), stdout=logf, stderr=subprocess.STDOUT)
        client = Client(f"http://127.0.0.1:{port}")
        try:
            _wait_warm(client, proc, workers)
            job_id = client.submit(str(usd), str(out / name / "f.####.exr"), f"1:{frames}",
                                   chunk=chunk, width=size, height=size, name="bench")
            job = client.wait(job_id, timeout=3600, poll_s=0.2)
            if job["state"] != "done":
                raise RuntimeError(f"bench job {job['state']}: {job['error']}")
            finished = sorted(f["finished_at"] for f in client.frames(job_id))
            return {"first_frame_s": finished[0] - job["created_at"],
                    "last_frame_s": finished[-1] - job["created_at"]}
        finally:
            proc.terminate()
            proc.wait(60)


def _wait_warm(client, proc, workers: int, timeout: float = 120.0) -> None:
    """Until every worker is idle with its render server started (imports done)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"hdjade serve exited with {proc.returncode}")
        if client.healthy():
            idle = [w for w in client.workers() if w["state"] == "idle" and w["render_pid"]]
            if len(idle) >= workers:
                time.sleep(1.0)  # let the render servers finish their warm imports
                return
        time.sleep(0.2)
    raise RuntimeError(f"service workers not ready after {timeout:g} s")


def _identical(a: Path, b: Path, frames: int) -> bool:
    import numpy as np

    from delegate.io.exr import read_exr

    for i in range(1, frames + 1):
        name = f"f.{i:04d}.exr"
        x, _ = read_exr(a / name)
        y, _ = read_exr(b / name)
        if sorted(x) != sorted(y) or any(not np.array_equal(x[k], y[k]) for k in x):
            return False
    return True


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- ``hdjade bench service`` (declared by delegate/bench/service.py) -------------------
def bench_arguments(p) -> None:
    """Flags of ``hdjade bench service``."""
    p.add_argument("--out", default="bench-service", help="work folder (results.json)")
    p.add_argument("--workers", type=int, default=2, help="W: workers and record processes")
    p.add_argument("--frames", type=int, default=48)
    p.add_argument("--size", type=int, default=64, help="image width and height")
    p.add_argument("--chunk", type=int, default=None, help="frames per chunk (frames/4W)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved runs; medians reported")


def bench_report(args) -> str:
    """Run the bench, keep results.json in ``--out``; the report for the CLI to print."""
    result = run_service_bench(args.out, args.workers, args.frames, args.size, args.chunk,
                               args.repeats)
    Path(args.out, "results.json").write_text(json.dumps(result, indent=2))
    return format_result(result)
