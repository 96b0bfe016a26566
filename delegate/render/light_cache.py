"""The shadow atlas, redrawn only for the lights that changed.

Each shadow-atlas tile is keyed by what it depends on (``LightLayout.tile_keys``: the
light, its tile matrices, the casters' versions). A frame redraws the tiles whose key
changed (one instanced draw over them, scissored clears). The translucency passes keyed on
these tiles (per prim SH bands, the capture) are ``delegate/translucency/cache.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field


from ..gl.bindings import Unit


@dataclass
class LightPassCache:
    """Owned by the Renderer (which calls ``shadows`` per frame and ``release`` at close);
    the translucency passes keyed on its tiles live in ``delegate/translucency/cache.py``."""

    renderer: object
    tile_keys: list = field(default_factory=list)

    def shadows(self, layout, casters):
        r = self.renderer
        if not layout.tiles or not casters:
            self.tile_keys = []
            return r.shadow.dummy_atlas()
        casters_key = tuple((g.prim_path, g.geometry_version, g.transform_version)
                            for g in casters)
        keys = layout.tile_keys(casters_key)
        if len(keys) != len(self.tile_keys) or r.shadow.atlas is None:
            dirty = None                               # new atlas layout: draw every tile
        else:
            dirty = [i for i, (a, b) in enumerate(zip(keys, self.tile_keys)) if a != b]
        if dirty is None or dirty:
            r.shadow.run(layout, casters, dirty if dirty and len(dirty) < len(keys) else None)
            if r.settings.peeled_thickness:
                r.thickness_peel.run(layout, casters)
        self.tile_keys = keys
        if r.settings.peeled_thickness and r.thickness_peel.atlas is not None:
            r.thickness_peel.atlas.use(Unit.THICKNESS_ATLAS)
        return r.shadow.atlas

    def release(self):
        self.tile_keys = []
