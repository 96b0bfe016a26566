"""Bad-input policy in one place: strict mode raises, default mode warns once and skips.

Readers call :meth:`Diagnostics.problem`; with ``strict`` it raises
:class:`~delegate.errors.PrimDataError`, otherwise it logs one warning, records it, and
(unless the problem is recoverable) raises :class:`SkipPrim` which the scene delegate
catches to leave the prim out of the snapshot.
"""

from __future__ import annotations

import logging

from ..errors import PrimDataError

log = logging.getLogger("hdjade.usd")


class SkipPrim(Exception):
    """Internal: the current prim is unusable and was reported; leave it out."""


class Diagnostics:
    """Collects the warnings of one prim read (the scene delegate keeps one per prim)."""

    def __init__(self, strict: bool):
        self.strict = strict
        self.warnings: list[str] = []

    def problem(self, prim_path: str, attribute: str, reason: str, *,
                recoverable: bool = False, consequence: str | None = None):
        """Report unusable data on ``<prim_path>.attribute``.

        recoverable=False: the prim is skipped (raises SkipPrim after the warning).
        recoverable=True: the reader carries on; ``consequence`` says what it did."""
        err = PrimDataError(prim_path, attribute, reason)
        if self.strict:
            raise err
        tail = consequence or ("ignored" if recoverable else "prim skipped")
        self.warn(f"{err}; {tail}")
        if not recoverable:
            raise SkipPrim(str(err))

    def warn(self, message: str):
        """A warning that never raises (unsupported features, fallbacks)."""
        log.warning("%s", message)
        self.warnings.append(message)
