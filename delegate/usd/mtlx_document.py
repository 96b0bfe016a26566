"""Materials that live in MaterialX documents referenced from USD.

usd-core cannot compose a ``.mtlx`` reference (no usdMtlx plugin), so we read those
documents ourselves (:func:`find_mtlx_material`, :func:`read_mtlx_material`); every file
the reading opens is checked first by the render's :class:`InputPolicy`, through the one
resolution :func:`texture_path`. How: docs/design.md § delegate/usd/mtlx_document.py.
"""

from __future__ import annotations

import functools
import glob
import html
import os
import re
from dataclasses import dataclass

from pxr import Ar, Sdf

from ..errors import InputRefused
from .inputs import ANYWHERE, InputPolicy
from .mtlx_library import _library, nodedef_of, python_value

MTLX_SUFFIX = ".mtlx"
MATERIALS_SCOPE = "/MaterialX/Materials"     # where usdMtlx puts a document's materials
MAX_INCLUDE_DEPTH = 16
# what MaterialX's reader takes for an include: an element named xi:include with an href
_XINCLUDE = re.compile(r"<\s*xi:include\b[^>]*?\bhref\s*=\s*(?:\"([^\"]*)\"|'([^']*)')", re.DOTALL)
_TILE_TOKENS = ("<UDIM>", "<UVTILE>")


@dataclass(frozen=True)
class MtlxMaterialRef:
    file: str            # resolved .mtlx path
    material: str        # surfacematerial name in it
    inputs: InputPolicy = ANYWHERE   # what the document may open


def find_mtlx_material(stage, material_path: str, inputs: InputPolicy = ANYWHERE
                       ) -> MtlxMaterialRef | None:
    """The .mtlx surfacematerial a binding to the missing prim ``material_path`` means,
    or None (the prim exists, or no ancestor references a document that has it)."""
    path = Sdf.Path(material_path)
    if not path.IsAbsolutePath() or stage.GetPrimAtPath(path):
        return None
    anchor = path.GetParentPath()
    while anchor != Sdf.Path.absoluteRootPath and not stage.GetPrimAtPath(anchor):
        anchor = anchor.GetParentPath()
    prim = stage.GetPrimAtPath(anchor)
    if not prim:
        return None
    relative = path.MakeRelativePath(anchor)
    for file, target in _mtlx_references(prim, inputs):
        inside = Sdf.Path(target).AppendPath(relative)
        if inside.GetParentPath() == Sdf.Path(MATERIALS_SCOPE):
            name = inside.name
            if name in _material_names(file, inputs):
                return MtlxMaterialRef(file, name, inputs)
    return None


def _mtlx_references(prim, inputs: InputPolicy):
    """(resolved .mtlx file, target prim path) of every reference on the prim's specs,
    each checked by ``inputs`` before anything reads it."""
    for spec in prim.GetPrimStack():
        for ref in spec.referenceList.GetAddedOrExplicitItems():
            if not ref.assetPath.lower().endswith(MTLX_SUFFIX):
                continue
            asset = Sdf.ComputeAssetPathRelativeToLayer(spec.layer, ref.assetPath)
            resolved = str(Ar.GetResolver().Resolve(asset))
            if not resolved:
                continue
            inputs.check(resolved, "MaterialX document", spec.layer.realPath or None)
            if os.path.isfile(resolved):
                yield resolved, str(ref.primPath or MATERIALS_SCOPE)


@functools.lru_cache(maxsize=64)
def _document(file: str, inputs: InputPolicy = ANYWHERE):
    """The document with its includes and the standard libraries; every file it names
    checked by ``inputs`` (cached per file and policy)."""
    doc = read_document(file, inputs)
    check_filenames(doc, file, inputs)
    doc.importLibrary(_library())
    return doc


def read_document(file: str, inputs: InputPolicy, referrer: str | None = None,
                  depth: int = 0):
    """``file`` and, depth first, the documents it ``xi:include``s (relative to the
    including document), each checked before it is read; a cycle or more than
    MAX_INCLUDE_DEPTH levels is refused."""
    import MaterialX as mx
    if depth > MAX_INCLUDE_DEPTH:
        raise InputRefused("MaterialX include", file, referrer,
                           f"is nested more than {MAX_INCLUDE_DEPTH} includes deep (a cycle?)")
    inputs.check(file, "MaterialX include" if referrer else "MaterialX document", referrer)
    doc = mx.createDocument()
    options = mx.XmlReadOptions()
    options.readXIncludeFunction = None          # includes are ours to check and read
    mx.readFromXmlFile(doc, file, mx.FileSearchPath(), options)
    for href in includes(file):
        path = os.path.normpath(os.path.join(os.path.dirname(file), href))
        doc.importLibrary(read_document(path, inputs, file, depth + 1))
    return doc


def includes(file: str) -> list[str]:
    """The ``href`` of every ``xi:include`` of a document (read as text: checked already)."""
    with open(file, encoding="utf-8", errors="replace") as f:
        text = f.read()
    return [html.unescape(a or b) for a, b in _XINCLUDE.findall(text) if a or b]


def texture_path(inp, document_file: str) -> str:
    """The path a filename input names: its value with the ``fileprefix`` in scope,
    relative to the document."""
    return os.path.normpath(os.path.join(os.path.dirname(document_file),
                                         inp.getResolvedValueString()))


def check_filenames(doc, file: str, inputs: InputPolicy) -> None:
    """Every filename input of the assembled document, UDIM/UVTILE tiles included."""
    import MaterialX as mx
    for element in doc.traverseTree():
        if not element.isA(mx.Input) or element.getType() != "filename" \
                or not element.getValueString():
            continue
        path = texture_path(element, file)
        where = f"{file} ({element.getNamePath()})"
        for candidate in _tiles(path):
            inputs.check(candidate, "texture", where)


def _tiles(path: str) -> list[str]:
    """``path``, or for a UDIM/UVTILE pattern its first tile and every tile on disk."""
    if not any(t in path for t in _TILE_TOKENS):
        return [path]
    first = path.replace("<UDIM>", "1001").replace("<UVTILE>", "u1_v1")
    pattern = glob.escape(path).replace("<UDIM>", "[0-9]" * 4).replace("<UVTILE>", "u*_v*")
    return [first] + sorted(glob.glob(pattern))


def _material_names(file: str, inputs: InputPolicy) -> set[str]:
    return {m.getName() for m in _document(file, inputs).getMaterialNodes()}


def surface_node(ref: MtlxMaterialRef):
    """The MtlxNode of the material's surface shader, or None when it has none."""
    material = _document(ref.file, ref.inputs).getNode(ref.material)
    inp = material.getInput("surfaceshader") if material is not None else None
    node = inp.getConnectedNode() if inp is not None else None
    return MtlxNode(node, ref.file) if node is not None else None


class MtlxNode:
    """A node of a MaterialX document behind mtlx_graph's node interface."""

    def __init__(self, node, file: str, notes: list[str] | None = None):
        self.node, self.file_path = node, file
        self.notes = [] if notes is None else notes
        self.node_id = nodedef_of(node)
        self.path = f"{file}:{node.getNamePath()}"

    def input(self, name: str):
        inp = self.node.getInput(name)
        if inp is None:
            return None, None
        upstream = inp.getConnectedNode()
        if upstream is not None:
            output = inp.getOutputString() or "out"
            return None, (MtlxNode(upstream, self.file_path, self.notes), output)
        value = inp.getValue()
        return (python_value(value) if value is not None else None), None

    def file(self, name: str) -> tuple[str, str]:
        inp = self.node.getInput(name)
        if inp is None or not inp.getValueString():
            return "", ""
        full = texture_path(inp, self.file_path)   # checked with the document
        return (full if os.path.isfile(full) else ""), inp.getResolvedValueString()

    def color_space(self, name: str) -> str | None:
        inp = self.node.getInput(name)
        return (inp.getActiveColorSpace() or None) if inp is not None else None
