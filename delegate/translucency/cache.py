"""What the glow tiers cache between frames: per prim its SH buffer (the seed's term for the
local lights: accumulation bands redone only for the lights whose shadow tiles changed) and
the translucent-shadow-map capture of the frame's glow prims (redrawn only when its key
changes).

Each accumulation band (one per light) is keyed by what it depends on
(``LightLayout.band_keys``: the light, its shadow tiles, the casters' versions). Per glow
prim a frame redraws the bands whose key changed and projects just those into the prim's SH
buffer; the other lights' coefficients stay. Moving one of eight lights costs one light's
cube band and SH band, not eight. Cube N and the proxy budget are the prim's plan's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..gl.bindings import SH_BLOCK_BYTES
from ..translucency.slots import tsm_lights


@dataclass
class _ShEntry:
    prim_key: tuple
    centre: np.ndarray
    bands: list
    buffer: object


@dataclass
class TranslucencyCache:
    """Owned by the Renderer; ``release`` at close."""

    renderer: object
    sh: dict = field(default_factory=dict)

    def sh_buffers(self, layout, prims, shadow_atlas, tile_keys, plans) -> dict:
        """Per glow prim ((GpuMesh, MaterialData) in ``prims``), its SH buffer. With the
        tsm model and every shadowed light served by the capture, no SH is computed: the
        prims get a zero buffer (their glow is the capture's)."""
        r, st = self.renderer, self.renderer.settings
        tsm = tsm_lights(layout) if st.translucency_model == "tsm" else []
        for path in [p for p in self.sh if p not in r.index.meshes]:
            self.sh.pop(path).buffer.release()         # the prim left the stage
        if not (tsm or any(t >= 0 for t in layout.first_tile)):
            return {}
        if tsm and all(i in tsm for i, t in enumerate(layout.first_tile) if t >= 0):
            zero = r.forward.empty_sh_buffer()     # every light's glow is the capture's
            return {g.prim_path: zero for g, _ in prims}
        bands = layout.band_keys(tile_keys) if tile_keys else []
        return {g.prim_path: self._prim_sh(g, material, layout, bands, shadow_atlas,
                                           plans.get(g.prim_path))
                for g, material in prims}

    def capture(self, layout, prims, shadow_atlas, tile_keys, material_versions):
        """The tsm model's capture of the glow prims (None when the model gives it nothing
        to do); redrawn only when its key changes."""
        r, st = self.renderer, self.renderer.settings
        if not (st.translucency and st.translucency_model == "tsm"):
            return None
        lights = tsm_lights(layout)
        if not prims or not lights:
            return r.tsm_capture.run(layout, [], shadow_atlas, None)
        light_keys = layout.key()
        key = (st.tsm_size, tuple(light_keys[i] for i in lights),
               tuple(tile_keys[layout.first_tile[i]] if layout.first_tile[i] >= 0 else None
                     for i in lights) if tile_keys else (),
               tuple((g.prim_path, g.geometry_version, g.transform_version,
                      material_versions.get(m.prim_path)) for g, m in prims))
        return r.tsm_capture.run(layout, [(g, m.translucent) for g, m in prims], shadow_atlas,
                                 key)

    def _prim_sh(self, g, material, layout, bands, shadow_atlas, plan):
        r, st = self.renderer, self.renderer.settings
        n = plan.cube if plan is not None and plan.cube else st.cube_face_size
        proxy = plan.proxy if plan is not None and plan.cube else st.proxy_triangles
        prim_key = (g.geometry_version, g.transform_version,
                    r.index.material_versions.get(material.prim_path), n, proxy,
                    st.accumulation_point, len(layout.lights))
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
            r.accumulate.run(g, layout, shadow_atlas, material.translucent.ior, centre, run,
                             face_size=n, proxy_triangles=proxy)
            with r.param.timed_pass("sh_project"):
                r.sh_project.run(r.accumulate.atlas, n, count, out=entry.buffer, bands=run)
        entry.prim_key, entry.centre, entry.bands = prim_key, centre, bands
        return entry.buffer

    def release(self):
        for entry in self.sh.values():
            entry.buffer.release()
        self.sh.clear()
