"""The layers a stage will compose, opened one by one after each is checked (the body of
``InputPolicy.open_layers``).

Breadth first from the root and session layers: sublayers belong to the layer stack of the
layer that names them (its expression variables), references and payloads start a layer
stack of their own (the referenced root layer's ``expressionVariables``, overridden by the
referencing stack's, as USD composes them). An asset path that is a variable expression
(```"${DIR}/set.usda"```) is evaluated with those variables before it is resolved, so the
layer it names is checked before USD could open it; one that does not evaluate names
nothing USD would open. A layer that is missing or does not parse is left to the stage
open, which reports it naming the file.
"""

from __future__ import annotations

import os

MAX_LAYER_VISITS = 10_000   # (layer, variables) pairs walked before the walk refuses


def walk_layers(policy, usd_path: str, session_layer: str | None) -> list:
    from ..errors import InputRefused

    held, seen = [], set()
    # a missing file or a folder is left to the stage open, which reports it by name
    tops = [_open(policy, p, None) for p in (usd_path, session_layer)
            if p and not os.path.isdir(p) and os.path.lexists(p)]
    variables = {}
    for layer in reversed([t for t in tops if t is not None]):  # the session's win
        variables = {**dict(layer.expressionVariables), **variables}
    todo = [(layer, variables) for layer in tops if layer is not None]
    while todo:
        layer, variables = todo.pop(0)
        key = (layer.identifier, tuple(sorted((k, repr(v)) for k, v in variables.items())))
        if key in seen:
            continue
        if len(seen) >= MAX_LAYER_VISITS:
            raise InputRefused("layer", layer.identifier, usd_path,
                               f"is one of more than {MAX_LAYER_VISITS} layers to compose")
        seen.add(key)
        held.append(layer)
        todo += _dependencies(policy, layer, variables)
    return held


def _dependencies(policy, layer, variables: dict) -> list:
    """(opened layer, its variables) for every sublayer, reference and payload of ``layer``."""
    sublayers = list(layer.subLayerPaths)
    others = [p for p in layer.GetCompositionAssetDependencies() if p not in sublayers]
    out = []
    for asset, own_stack in [(p, True) for p in sublayers] + [(p, False) for p in others]:
        child = _open(policy, _resolve(layer, _evaluate(asset, variables)), layer)
        if child is None:
            continue
        out.append((child, variables if own_stack
                    else {**dict(child.expressionVariables), **variables}))
    return out


def _evaluate(asset: str, variables: dict) -> str:
    from pxr import Sdf
    if not Sdf.VariableExpression.IsExpression(asset):
        return asset
    result = Sdf.VariableExpression(asset).Evaluate(variables)
    return result.value if not result.errors and isinstance(result.value, str) else ""


def _resolve(layer, asset_path: str) -> str:
    from pxr import Ar, Sdf
    if not asset_path:
        return ""
    path, _args = Sdf.Layer.SplitIdentifier(asset_path)
    anchored = Sdf.ComputeAssetPathRelativeToLayer(layer, path) if path else ""
    return str(Ar.GetResolver().Resolve(anchored)) if anchored else ""


def _open(policy, identifier: str, referrer):
    """The layer, checked before it is opened; None when there is nothing to open."""
    from pxr import Sdf, Tf
    if not identifier:
        return None
    policy.check(identifier, "layer",
                 (referrer.realPath or referrer.identifier) if referrer is not None else None)
    try:
        return Sdf.Layer.FindOrOpen(identifier)
    except Tf.ErrorException:
        return None
