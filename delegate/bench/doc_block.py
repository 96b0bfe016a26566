"""A bench's tables inside a docs page: the block between ``<!-- bench:NAME -->`` and
``<!-- /bench:NAME -->`` holds the command line that wrote it and that command's report.

``hdjade bench … --doc PAGE [--doc-block NAME]`` calls :func:`write_block` after the run:
only that block changes, every other byte of the page stays as it was.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import OutputError
from ..io.atomic import atomic_write

BEGIN = "<!-- bench:{name} -->"
END = "<!-- /bench:{name} -->"
BLOCK_NAME = re.compile(r"[a-z0-9][a-z0-9_.-]*\Z")


def block_text(command: str, report: str) -> str:
    """What goes between the markers: the command as a shell block, then its report
    (markdown as it is; plain text, without a table in it, fenced)."""
    report = report.strip()
    if not any(line.startswith("|") for line in report.splitlines()):
        report = f"```text\n{report}\n```"
    return f"\n```sh\n{command}\n```\n\n{report}\n\n"


def replace_block(page: str, name: str, command: str, report: str, where: str = "page") -> str:
    """``page`` with block ``name`` rewritten; the page must hold it exactly once."""
    if not BLOCK_NAME.match(name):
        raise OutputError(f"{where}: {name!r} is not a block name (a-z, 0-9, '.', '-', '_')")
    begin, end = BEGIN.format(name=name), END.format(name=name)
    if page.count(begin) != 1 or page.count(end) != 1:
        raise OutputError(f"{where}: needs exactly one {begin} … {end} block "
                          f"(found {page.count(begin)} and {page.count(end)})")
    start, stop = page.index(begin) + len(begin), page.index(end)
    if stop < start:
        raise OutputError(f"{where}: {end} comes before {begin}")
    return page[:start] + block_text(command, report) + page[stop:]


def write_block(path: str | Path, name: str, command: str, report: str) -> Path:
    """Rewrite block ``name`` of the page at ``path`` in place (atomically)."""
    path = Path(path)
    try:
        page = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise OutputError(f"{path}: cannot read the docs page: {e}") from e
    data = replace_block(page, name, command, report, where=str(path)).encode("utf-8")
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data), "docs page")
