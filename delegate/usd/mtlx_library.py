"""MaterialX node definitions: the default value of every input of a nodedef, read from
the standard libraries that ship with the ``materialx`` package (``libraries/``:
stdlib, pbrlib, bxdf — standard_surface 1.0.1, open_pbr_surface 1.1, UsdPreviewSurface).

A USD shader prim names its nodedef in ``info:id`` (``ND_standard_surface_surfaceshader``)
and authors only the inputs that differ from the definition, so the definition's
defaults are what every other input means. MaterialX is imported on first use (never at
import time of the delegate); the library document is loaded once per process (~0.1 s).
"""

from __future__ import annotations

import functools

from ..errors import HdJadeError


class MaterialXUnavailable(HdJadeError):
    """The ``materialx`` package is not installed (it is a dependency of hdjade)."""


@functools.cache
def _library():
    try:
        import MaterialX as mx
    except ImportError as e:                      # pragma: no cover - a broken install
        raise MaterialXUnavailable("MaterialX networks need the 'materialx' package "
                                   "(pip install materialx)") from e
    doc = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), doc)
    return doc


def python_value(value):
    """A MaterialX value (Color3, Vector2, float, int, bool, str) as float tuples for
    vectors and colours, else the plain Python value."""
    if hasattr(value, "asTuple"):
        return tuple(float(c) for c in value.asTuple())
    return value


@functools.cache
def nodedef_defaults(nodedef: str) -> dict:
    """{input name: default value} of a nodedef (inherited inputs included); an empty
    dict for a name the libraries do not define. Inputs without a value (``normal``,
    ``texcoord``: geometric defaults) map to None."""
    definition = _library().getNodeDef(nodedef)
    if definition is None:
        return {}
    return {inp.getName(): python_value(inp.getValue()) for inp in definition.getActiveInputs()}


def nodedef_of(node) -> str | None:
    """The nodedef name a MaterialX document node resolves to (category + type + inputs),
    searched in the standard libraries as well as the node's own document."""
    definition = node.getNodeDef()
    if definition is None:
        matches = _library().getMatchingNodeDefs(node.getCategory())
        typed = [d for d in matches if d.getType() == node.getType()]
        definition = typed[0] if typed else None
    return definition.getName() if definition is not None else None
