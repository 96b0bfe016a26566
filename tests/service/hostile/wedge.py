"""Fault injection for the cancel and prepare-timeout tests: a Recorder whose stage open
blocks in ``open()`` on a FIFO no writer ever opens — what USD's open does on a hung
network mount, which no check before the open can see. The render server imports it by
name (``Worker(config, factory=WEDGED)``) and reads the job's options with this
module's ``RecordOptions``."""

from __future__ import annotations

from delegate.record import Recorder, RecordOptions

__all__ = ["RecordOptions", "WedgedRecorder"]
WEDGED = "tests.service.hostile.wedge:WedgedRecorder"
WEDGE_SUFFIX = "-wedge.usda"   # a stage named so blocks on <name>.fifo next to it


class WedgedRecorder(Recorder):
    def __init__(self, options, *args, **kwargs):
        if options.usd_path.endswith(WEDGE_SUFFIX):
            with open(options.usd_path[: -len(WEDGE_SUFFIX)] + ".fifo", "rb") as stuck:
                stuck.read()
        super().__init__(options, *args, **kwargs)
