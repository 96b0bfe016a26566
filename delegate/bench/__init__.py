"""Benchmarks: ``accuracy`` (against Mitsuba references), stability probes, and the
registry of ``hdjade bench`` sub-benches (see ``delegate/cli/bench.py``)."""
