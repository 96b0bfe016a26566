"""hdJade batch render service: queue, warm workers, crash recovery, HTTP API, monitor.

Layout: ``config`` (ServiceConfig) · ``errors`` (typed errors → one outcome each) ·
``db`` (tables, the source of truth) · ``queue`` (the narrow Huey interface) ·
``jobs`` (submission and control) · ``leases`` (claim, heartbeat, fencing, reaper) ·
``render_server`` (the GL subprocess) · ``worker`` (the loop) · ``server`` (``hdjade serve``)
· ``api`` + ``schemas`` + ``views`` + ``thumbnails`` + ``monitor/`` (HTTP and the page) ·
``client`` (standard-library client for DCC tools) · ``commands`` (CLI bodies) ·
``recording`` (the one boundary with ``delegate.record``) · ``shot`` + ``bench``.
"""
