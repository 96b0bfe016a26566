"""Opening stages, with errors that name the file (usdrecord's ``--sessionLayer`` and
``--mask`` included)."""

from __future__ import annotations

import os
import re

from pxr import Sdf, Tf, Usd, UsdGeom

from ..errors import StageOpenError


def open_stage(path: str, session_layer: str | None = None, mask: list[str] | None = None,
               load_payloads: bool = True) -> Usd.Stage:
    """Open ``path`` (optionally with a session layer and a population mask of prim
    paths). Raises :class:`StageOpenError` naming the file for a missing file, a parse
    or composition error, or a bad mask path; Tf errors are chained with ``from``."""
    root = _open_layer(path)
    session = _open_layer(session_layer) if session_layer else None
    load = Usd.Stage.LoadAll if load_payloads else Usd.Stage.LoadNone
    try:
        if mask:
            population = Usd.StagePopulationMask()
            for prim_path in mask:
                if not Sdf.Path.IsValidPathString(prim_path):
                    raise StageOpenError(path, f"invalid mask path {prim_path!r}")
                population.Add(Sdf.Path(prim_path))
            stage = Usd.Stage.OpenMasked(root, session, population, load) if session else \
                Usd.Stage.OpenMasked(root, population, load)
        else:
            stage = Usd.Stage.Open(root, session, load) if session else Usd.Stage.Open(root, load)
    except Tf.ErrorException as e:
        raise StageOpenError(path, _first_line(e)) from e
    if stage is None:
        raise StageOpenError(path, "USD returned no stage")
    return stage


def _open_layer(path: str) -> Sdf.Layer:
    if os.path.isdir(path):
        raise StageOpenError(path, "is a directory, not a USD file")
    if not os.path.isfile(path):
        raise StageOpenError(path, "no such file")
    try:
        layer = Sdf.Layer.FindOrOpen(path)
    except Tf.ErrorException as e:
        raise StageOpenError(path, _first_line(e)) from e
    if layer is None:
        raise StageOpenError(path, "not a USD layer")
    return layer


_TF_ERROR = re.compile(r"Error in '[^']*' at line \d+ in file \S+ : '(.*?)'\s*$", re.DOTALL)
_CPP_NAMESPACE = re.compile(r"pxrInternal_v\d+_\d+__pxrReserved__::")
MAX_MESSAGE = 300        # characters of a USD error kept in the one-line message


def _first_line(e: Exception) -> str:
    """The message of a Tf error without its C++ origin ("Error in 'pxrInternal_…::
    Sdf_TextFileFormatParser::…' at line 48 in file …/textParserHelpers.h : '…'"):
    only the quoted commentary, on one line, cut at a word boundary."""
    text = str(e)
    match = _TF_ERROR.search(text)
    text = " ".join(_CPP_NAMESPACE.sub("", match.group(1) if match else text).split())
    if len(text) > MAX_MESSAGE:
        text = text[:MAX_MESSAGE].rsplit(" ", 1)[0] + " …"
    return text or type(e).__name__


def stage_units(stage) -> tuple[float, str]:
    """(metersPerUnit, upAxis) of the stage, with USD's fallbacks (0.01, "Y")."""
    return float(UsdGeom.GetStageMetersPerUnit(stage)), str(UsdGeom.GetStageUpAxis(stage))
