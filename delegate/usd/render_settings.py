"""``--renderSettingsPrimPath``: a UsdRender.Settings prim's resolution and camera.

The first RenderProduct's own ``resolution``/``camera`` win over the settings prim's,
as in UsdRender's spec (products override). Values become ``--set``-style overrides.
"""

from __future__ import annotations

from pxr import Sdf, UsdRender

from ..errors import SettingsError


def _settings_prim(stage, path: str) -> UsdRender.Settings:
    prim = stage.GetPrimAtPath(Sdf.Path(path)) if Sdf.Path.IsValidPathString(path) else None
    if not prim or not prim.IsA(UsdRender.Settings):
        raise SettingsError(f"{stage.GetRootLayer().identifier}: <{path}> is not a "
                            "UsdRender.Settings prim")
    return UsdRender.Settings(prim)


def _products(stage, settings: UsdRender.Settings):
    out = []
    for target in settings.GetProductsRel().GetForwardedTargets():
        prim = stage.GetPrimAtPath(target)
        if prim and prim.IsA(UsdRender.Product):
            out.append(UsdRender.Product(prim))
    return out


def _authored(attr):
    return attr.Get() if attr and attr.HasAuthoredValue() else None


def read_render_settings(stage, path: str) -> dict[str, str]:
    settings = _settings_prim(stage, path)
    resolution = _authored(settings.GetResolutionAttr())
    for product in _products(stage, settings)[:1]:
        resolution = _authored(product.GetResolutionAttr()) or resolution
    if resolution is None:
        return {}
    return {"width": str(int(resolution[0])), "height": str(int(resolution[1]))}


def render_settings_camera(stage, path: str) -> str | None:
    settings = _settings_prim(stage, path)
    for product in _products(stage, settings)[:1]:
        targets = product.GetCameraRel().GetForwardedTargets()
        if targets:
            return str(targets[0])
    targets = settings.GetCameraRel().GetForwardedTargets()
    return str(targets[0]) if targets else None
