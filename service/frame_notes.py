"""What a worker notes about a frame besides its state: the renderer's warnings, bounded
for the frame row, and each logged once per job (``leases.Leases.advance`` uses both)."""

from __future__ import annotations

MAX_FRAME_WARNINGS = 20   # renderer warnings kept per frame row
MAX_WARNING_CHARS = 500
MAX_WARNED_JOBS = 64      # jobs whose logged warnings a worker remembers


def bounded_warnings(warnings) -> list[str]:
    """At most MAX_FRAME_WARNINGS warnings of at most MAX_WARNING_CHARS, the rest counted."""
    out = [str(w)[:MAX_WARNING_CHARS] for w in warnings[:MAX_FRAME_WARNINGS]]
    if len(warnings) > MAX_FRAME_WARNINGS:
        out.append(f"(and {len(warnings) - MAX_FRAME_WARNINGS} more warnings)")
    return out


class WarningLog:
    """The warnings a worker has logged per job: each goes to the job's log once per
    worker, while every frame row keeps its own list."""

    def __init__(self):
        self._seen: dict[str, set[str]] = {}

    def first_seen(self, job_id: str, warnings: list[str]) -> list[str]:
        if len(self._seen) > MAX_WARNED_JOBS:
            self._seen.clear()
        seen = self._seen.setdefault(job_id, set())
        new = [w for w in warnings if w not in seen]
        seen.update(new)
        return new
