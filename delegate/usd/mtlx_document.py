"""Materials that live in MaterialX documents referenced from USD.

USD references a ``.mtlx`` file as a layer (``references = @look.mtlx@</MaterialX/Materials>``);
only OpenUSD builds with the usdMtlx file-format plugin can open it — usd-core cannot,
so the reference fails to compose and a binding to ``…/mtlx/bubblegum`` targets a prim
that does not exist (the usd-wg StandardShaderBall's ``example_material`` variants). We
read those documents ourselves: :func:`find_mtlx_material` walks up the missing material
path to the prim that carries the ``.mtlx`` references (its prim stack), and maps the rest
of the path the way usdMtlx does (``/MaterialX/Materials/<surfacematerial name>``);
:func:`read_mtlx_material` parses the document with the ``materialx`` package and reads
the surfacematerial's surface shader through the same network evaluator as UsdShade
networks (:class:`MtlxNode` is the node interface of mtlx_graph.py).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

from pxr import Ar, Sdf

from .mtlx_library import _library, nodedef_of, python_value

MTLX_SUFFIX = ".mtlx"
MATERIALS_SCOPE = "/MaterialX/Materials"     # where usdMtlx puts a document's materials


@dataclass(frozen=True)
class MtlxMaterialRef:
    file: str            # resolved .mtlx path
    material: str        # surfacematerial name in it


def find_mtlx_material(stage, material_path: str) -> MtlxMaterialRef | None:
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
    for file, target in _mtlx_references(prim):
        inside = Sdf.Path(target).AppendPath(relative)
        if inside.GetParentPath() == Sdf.Path(MATERIALS_SCOPE):
            name = inside.name
            if name in _material_names(file):
                return MtlxMaterialRef(file, name)
    return None


def _mtlx_references(prim):
    """(resolved .mtlx file, target prim path) of every reference on the prim's specs."""
    for spec in prim.GetPrimStack():
        for ref in spec.referenceList.GetAddedOrExplicitItems():
            if not ref.assetPath.lower().endswith(MTLX_SUFFIX):
                continue
            asset = Sdf.ComputeAssetPathRelativeToLayer(spec.layer, ref.assetPath)
            resolved = str(Ar.GetResolver().Resolve(asset))
            if resolved and os.path.isfile(resolved):
                yield resolved, str(ref.primPath or MATERIALS_SCOPE)


@functools.lru_cache(maxsize=64)
def _document(file: str):
    import MaterialX as mx
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, file)
    doc.importLibrary(_library())
    return doc


def _material_names(file: str) -> set[str]:
    return {m.getName() for m in _document(file).getMaterialNodes()}


def surface_node(ref: MtlxMaterialRef):
    """The MtlxNode of the material's surface shader, or None when it has none."""
    material = _document(ref.file).getNode(ref.material)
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
        authored = inp.getResolvedValueString()
        full = os.path.normpath(os.path.join(os.path.dirname(self.file_path), authored))
        return (full if os.path.isfile(full) else ""), authored

    def color_space(self, name: str) -> str | None:
        inp = self.node.getInput(name)
        return (inp.getActiveColorSpace() or None) if inp is not None else None
