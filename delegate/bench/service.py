"""``hdjade bench service``: frames per second through the queue with W warm workers over
W concurrent ``hdjade record`` processes on the same frames, and submit-to-first-frame
latency. The measurement lives in ``service/bench.py``; this module only declares it
(``BENCH``: the bench CLI registers it)."""

from service.bench import bench_arguments, bench_report

BENCH = ("service", "queue throughput vs W `hdjade record` processes; first-frame latency",
         bench_arguments, bench_report)
