"""``hdjade bench service``: frames per second through the queue with W warm workers over
W concurrent ``hdjade record`` processes on the same frames, and submit-to-first-frame
latency. The measurement lives in ``service/bench.py``; this module only declares it
(``BENCH``: the bench CLI registers it)."""

from service.cli import add_bench_arguments, run_bench_command

BENCH = ("service", "queue throughput vs W `hdjade record` processes; first-frame latency",
         add_bench_arguments, run_bench_command)
