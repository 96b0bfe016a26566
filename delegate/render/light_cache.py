"""The light-dependent passes, redone only for the lights that changed.

Each shadow-atlas tile and each accumulation band (one per light) is keyed by what it
depends on (``LightLayout.tile_keys`` / ``band_keys``: the light, its tile matrices, the
casters' versions). A frame redraws the tiles whose key changed (one instanced draw over
them, scissored clears), and per translucent prim the bands whose light or shadow tiles
changed, then projects just those bands into the prim's SH buffer; the other lights'
coefficients stay. Moving one of eight lights costs one light's shadow, cube band and SH
band, not eight.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..passes.forward import SH_BLOCK_BYTES
from ..passes.thickness_peel import THICKNESS_ATLAS_UNIT
from ..passes.tsm_capture import tsm_lights


@dataclass
class _ShEntry:
    prim_key: tuple
    centre: np.ndarray
    bands: list
    buffer: object


def translucent_prims(snapshot, in_view) -> list:
    """(GpuMesh, MaterialData) of the prims in view whose material is translucent."""
    return [(g, m) for g in in_view
            for m in [snapshot.material_of(g.data)] if m is not None and m.translucent]


@dataclass
class LightPassCache:
    """Owned by the Renderer (which calls ``shadows`` and ``translucency`` per frame and
    ``release`` at close); holds the per-prim SH buffers."""

    renderer: object
    tile_keys: list = field(default_factory=list)
    sh: dict = field(default_factory=dict)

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
            r.thickness_peel.atlas.use(THICKNESS_ATLAS_UNIT)
        return r.shadow.atlas

    def translucency(self, snapshot, layout, in_view, shadow_atlas) -> dict:
        """Per translucent prim in view, its SH buffer (the seed's term). With the tsm
        model and every shadowed light served by the capture, no SH is computed: the prims
        get a zero buffer (their glow is the capture's: ``capture``)."""
        r, st = self.renderer, self.renderer.settings
        tsm = tsm_lights(layout) if st.translucency and st.translucency_model == "tsm" else []
        if not (st.translucency and (tsm or any(t >= 0 for t in layout.first_tile))):
            return {}
        for path in [p for p in self.sh if p not in r.index.meshes]:
            self.sh.pop(path).buffer.release()         # the prim left the stage
        prims = translucent_prims(snapshot, in_view)
        if tsm and all(i in tsm for i, t in enumerate(layout.first_tile) if t >= 0):
            zero = r.forward.empty_sh_buffer()     # every light's glow is the capture's
            return {g.prim_path: zero for g, _ in prims}
        bands = layout.band_keys(self.tile_keys) if self.tile_keys else []
        return {g.prim_path: self._prim_sh(g, material, layout, bands, shadow_atlas)
                for g, material in prims}

    def capture(self, snapshot, layout, in_view, shadow_atlas):
        """The tsm model's capture of the translucent prims in view (None when the model,
        the lights or the prims give it nothing to do); redrawn only when its key changes."""
        r, st = self.renderer, self.renderer.settings
        if not (st.translucency and st.translucency_model == "tsm"):
            return None
        prims = translucent_prims(snapshot, in_view)
        lights = tsm_lights(layout)
        if not prims or not lights:
            return r.tsm_capture.run(layout, [], shadow_atlas, None)
        light_keys = layout.key()
        key = (st.tsm_size, tuple(light_keys[i] for i in lights),
               tuple(self.tile_keys[layout.first_tile[i]] if layout.first_tile[i] >= 0 else None
                     for i in lights) if self.tile_keys else (),
               tuple((g.prim_path, g.geometry_version, g.transform_version,
                      r.index.material_versions.get(m.prim_path)) for g, m in prims))
        return r.tsm_capture.run(layout, [(g, m.translucent) for g, m in prims], shadow_atlas,
                                 key)

    def _prim_sh(self, g, material, layout, bands, shadow_atlas):
        r, st = self.renderer, self.renderer.settings
        prim_key = (g.geometry_version, g.transform_version,
                    r.index.material_versions.get(material.prim_path), st.cube_face_size,
                    st.proxy_triangles, st.accumulation_point, len(layout.lights))
        centre = r.accumulate.centre(g, layout)
        entry = self.sh.get(g.prim_path)
        if entry is None:
            entry = self.sh[g.prim_path] = _ShEntry(None, None, [],
                                                    r.ctx.buffer(reserve=SH_BLOCK_BYTES))
        fresh = entry.prim_key != prim_key or entry.centre is None or \
            not np.array_equal(entry.centre, centre) or len(entry.bands) != len(bands)
        dirty = list(range(len(bands))) if fresh else \
            [b for b, (new, old) in enumerate(zip(bands, entry.bands)) if new != old]
        count = max(len(layout.lights), 1)
        runs = [range(count)] if fresh or len(dirty) == count else [range(b, b + 1) for b in dirty]
        for run in runs if dirty or fresh else []:
            r.accumulate.run(g, layout, shadow_atlas, material.translucent.ior, centre, run)
            with r.param.timed_pass("sh_project"):
                r.sh_project.run(r.accumulate.atlas, st.cube_face_size, count,
                                 out=entry.buffer, bands=run)
        entry.prim_key, entry.centre, entry.bands = prim_key, centre, bands
        return entry.buffer

    def release(self):
        for entry in self.sh.values():
            entry.buffer.release()
        self.sh.clear()
        self.tile_keys = []
