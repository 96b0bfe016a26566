"""The service's job controls, each stated once."""

# What each control does, stated once: each command's --help, the API's descriptions
# (api.py) and the README's service section say these very words (a test compares them).
CONTROL_VERBS = {
    "cancel": "cancel a job: the frame in flight is abandoned at once (its render server is "
              "killed, so that frame is never written), no further frame starts, and the "
              "frames already done are kept",
    "pause": "pause a job: the frame in flight finishes and is kept, then no frame starts "
             "until it is resumed",
    "resume": "resume a paused job",
    "retry": "re-run the failed or canceled frames of a job (done frames are kept)",
}
