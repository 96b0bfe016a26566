"""The renderer's limits, stated once.

Who reads them: the validator (``settings.RenderSettings.validate``, ``record.parse_frames``),
the CLI's ``--help`` (``record_options.py``), the service's request schema and checks, and
``docs/service.md`` (its limits table is :func:`limits_table`, and a test compares the two).
"""

from __future__ import annotations

MIN_IMAGE_SIDE = 16            # pixels: below this the shadow and SH passes have no texels
MAX_IMAGE_SIDE = 2**31 - 1     # pixels: OpenEXR data windows are 32-bit; bigger frames
                               # render in tiles and stream to the file in bands
MAX_FRAMES = 100_000           # frames of one frame spec (one job, one `hdjade record`)


def image_side_range() -> str:
    """``16–2,147,483,647 px`` as the help text and the docs print it."""
    return f"{MIN_IMAGE_SIDE}–{MAX_IMAGE_SIDE:,} px"


def limits_table() -> str:
    """The Markdown table docs/service.md carries (tests/service/hostile checks it)."""
    rows = [("image width and height", image_side_range() + " a side (`-w`, "
             "`--imageHeight`, `width`/`height`)"),
            ("frames per job or `hdjade record`", f"{MAX_FRAMES:,} (`--frames`, `frames`)"),
            ("frames per chunk", f"1–{MAX_FRAMES:,} (`--chunk`, `chunk`)")]
    lines = ["| limit | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines)
