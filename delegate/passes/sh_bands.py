"""The seed's SH term per glow prim: its cube accumulation and SH projection, one band per
light, redone only for the lights whose shadow tiles changed.

Each band is keyed by what it depends on (``LightLayout.band_keys``: the light, its shadow
tiles, the casters' versions). Per prim a frame redraws the bands whose key changed and
projects just those into the prim's SH buffer; the other lights' coefficients stay, so
moving one of eight lights costs one light's cube band and SH band. Cube N and the proxy
budget are the prim's plan's. With the tsm model and every shadowed light served by the
capture, no SH is computed: the prims get the zero buffer (their glow is the capture's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gl.bindings import SH_BLOCK_BYTES
from ..translucency.slots import tsm_lights
from .accumulate import AccumulatePass
from .sh_project import ShProjectPass


@dataclass
class _ShEntry:
    prim_key: tuple
    centre: np.ndarray
    bands: list
    buffer: object


@dataclass(frozen=True)
class ShBuffers:
    """Prim path → its SH coefficient buffer (a uniform block of MAX_LIGHTS × 9 vec4s)."""
    buffers: dict

    def get(self, prim_path: str):
        return self.buffers.get(prim_path)


class ShBandsPass:
    """Owns the accumulation and projection passes and one SH buffer per glow prim (freed
    when the prim leaves, or by ``release``)."""

    def __init__(self, param):
        self.param = param
        self.accumulate = AccumulatePass(param)
        self.project = ShProjectPass(param.ctx, param.programs)
        self._entries: dict[str, _ShEntry] = {}
        self._zero = None

    def run(self, layout, prims, shadows, plans, material_versions, alive) -> ShBuffers:
        """Per glow prim ((GpuMesh, MaterialData) in ``prims``) its SH buffer; ``alive``:
        the prim paths still on the stage (the others' buffers are freed)."""
        st = self.param.settings
        tsm = tsm_lights(layout) if st.translucency_model == "tsm" else []
        for path in [p for p in self._entries if p not in alive]:
            self._entries.pop(path).buffer.release()
        if not (tsm or any(t >= 0 for t in layout.first_tile)):
            return ShBuffers({})
        if tsm and all(i in tsm for i, t in enumerate(layout.first_tile) if t >= 0):
            return ShBuffers({g.prim_path: self.zero() for g, _ in prims})
        bands = layout.band_keys(list(shadows.tile_keys)) if shadows.tile_keys else []
        return ShBuffers({g.prim_path: self._prim(g, material, layout, bands, shadows.texture,
                                                  plans.get(g.prim_path), material_versions)
                          for g, material in prims})

    def zero(self):
        """The all-zero SH block (prims whose glow is not the SH term's)."""
        if self._zero is None:
            self._zero = self.param.ctx.buffer(reserve=SH_BLOCK_BYTES)
        return self._zero

    def _prim(self, g, material, layout, bands, shadow_atlas, plan, material_versions):
        st = self.param.settings
        n = plan.cube if plan is not None and plan.cube else st.cube_face_size
        proxy = plan.proxy if plan is not None and plan.cube else st.proxy_triangles
        prim_key = (g.geometry_version, g.transform_version,
                    material_versions.get(material.prim_path), n, proxy,
                    st.accumulation_point, len(layout.lights))
        centre = self.accumulate.centre(g, layout)
        entry = self._entries.get(g.prim_path)
        if entry is None:
            entry = self._entries[g.prim_path] = _ShEntry(
                None, None, [], self.param.ctx.buffer(reserve=SH_BLOCK_BYTES))
        fresh = entry.prim_key != prim_key or entry.centre is None or \
            not np.array_equal(entry.centre, centre) or len(entry.bands) != len(bands)
        dirty = list(range(len(bands))) if fresh else \
            [b for b, (new, old) in enumerate(zip(bands, entry.bands)) if new != old]
        count = max(len(layout.lights), 1)
        runs = [range(count)] if fresh or len(dirty) == count else [range(b, b + 1) for b in dirty]
        for run in runs if dirty or fresh else []:
            self.accumulate.run(g, layout, shadow_atlas, material.translucent.ior, centre, run,
                                face_size=n, proxy_triangles=proxy)
            with self.param.timed_pass("sh_project"):
                self.project.run(self.accumulate.atlas, n, count, out=entry.buffer, bands=run)
        entry.prim_key, entry.centre, entry.bands = prim_key, centre, bands
        return entry.buffer

    def read(self, prim_path: str, light_count: int) -> np.ndarray | None:
        """(L, 9, 3) SH coefficients of a prim's buffer (tests), or None."""
        entry = self._entries.get(prim_path)
        return None if entry is None else ShProjectPass.read(entry.buffer, light_count)

    def release(self):
        for entry in self._entries.values():
            entry.buffer.release()
        self._entries.clear()
        if self._zero is not None:
            self._zero.release()
            self._zero = None
        self.accumulate.release()
        self.project.release()
