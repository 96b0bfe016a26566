"""hdJade batch render service: queue, warm workers, crash recovery, HTTP API, monitor.

Layout: ``config`` (ServiceConfig) · ``errors`` (typed errors → one outcome each) ·
``db`` (tables, the source of truth) · ``queue`` (the narrow Huey interface: job hints) ·
``scheduling`` (which chunk a claim takes, hints per job) · ``jobs`` (submission and
control) · ``claims`` (output claims) · ``leases`` + ``recovery`` (claim, heartbeat,
fencing; reaper, reconcile) · ``render_server`` + ``render_job`` (the GL subprocess, both
ends) · ``worker`` (the loop) · ``frame_notes`` (warnings per frame) · ``server``
(``hdjade serve``) · ``api`` + ``schemas`` + ``views`` + ``thumbnails`` + ``monitor/``
(HTTP and the page) · ``client`` (standard-library client for DCC tools) · ``commands``
(argparse of the service subcommands) + ``cli`` (their bodies) · ``recording`` (the one
boundary with ``delegate.record``) · ``paths`` + ``validation`` (what a submission may
name) · ``shot`` + ``bench``.
"""
