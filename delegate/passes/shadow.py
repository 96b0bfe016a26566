"""Shadow pass: every shadow tile of every light in one R32F atlas, one instanced draw
per caster mesh (instances = tiles × mesh instances: the six faces of a point light are
six instances). Texels store the light's distance metric (lights.glsl); cleared texels
hold SHADOW_FAR_METRIC. Each tile is keyed by what it depends on
(``LightLayout.tile_keys``: the light, its matrix, the casters' versions); a frame redraws
only the tiles whose key changed (scissored clears) and returns a :class:`ShadowAtlas`.

Casters above ``shadowProxyTriangles`` draw their decimated proxy (render/proxy.py) into
the tiles whose texel footprint hides it: where the proxy's error (99th percentile of the
distance from the mesh, world units) is at most SHADOW_PROXY_MAX_TEXELS of the tile's
texel at the caster (a second instanced draw for the other tiles)."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from ..gl.bindings import SHADOW_FAR_METRIC, Unit
from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms, tile_clipping
from ..lighting.kinds import kind_of
from ..lighting.layout import MAX_SHADOW_TILES, LightLayout
from ..prims.batches import MergedMeshes
from .thickness_peel import ThicknessPeelPass

SHADOW_PROXY_MAX_TEXELS = 0.5   # proxy error allowed, in shadow texels at the caster


@dataclass(frozen=True)
class ShadowAtlas:
    """The frame's shadow maps: the atlas texture (a 1×1 far-metric one when nothing is
    shadowed), each tile's key (what the translucency passes keyed on a tile compare) and
    the peeled-thickness atlas when that setting is on."""
    texture: moderngl.Texture
    tile_keys: tuple = ()
    thickness: moderngl.Texture | None = None

    def bind(self):
        self.texture.use(Unit.SHADOW_ATLAS)
        if self.thickness is not None:
            self.thickness.use(Unit.THICKNESS_ATLAS)


class ShadowPass:
    """Owns the shadow atlas (and, with ``peeled_thickness``, the thickness pass); the
    Renderer calls ``run`` per frame and ``release`` at close."""

    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (1,))
        self._dummy = None
        self._batches = MergedMeshes(param, "shadow")   # small casters drawn as one
        self._peel = ThicknessPeelPass(param)
        self._keys: tuple = ()

    def run(self, layout: LightLayout, casters) -> ShadowAtlas:
        """The atlas of ``layout``'s tiles over ``casters`` (GpuMesh), redrawing the tiles
        whose key changed since the last frame."""
        if not layout.tiles or not casters:
            self._keys = ()
            return ShadowAtlas(self.dummy_atlas())
        keys = tuple(layout.tile_keys(tuple((g.prim_path, g.geometry_version,
                                             g.transform_version) for g in casters)))
        if len(keys) != len(self._keys) or self.atlas is None:
            dirty = None                               # new atlas layout: draw every tile
        else:
            dirty = [i for i, (a, b) in enumerate(zip(keys, self._keys)) if a != b]
        peeled = self.param.settings.peeled_thickness
        if dirty is None or dirty:
            self.draw(layout, casters, dirty if dirty and len(dirty) < len(keys) else None)
            if peeled:
                self._peel.run(layout, casters)
        self._keys = keys
        return ShadowAtlas(self.atlas, keys, self._peel.atlas if peeled else None)

    @property
    def atlas(self) -> moderngl.Texture | None:
        return self._target.textures[0] if self._target.textures else None

    def dummy_atlas(self) -> moderngl.Texture:
        """A 1×1 far-metric atlas bound when nothing is shadowed."""
        if self._dummy is None:
            self._dummy = self.param.ctx.texture((1, 1), 1, np.array([SHADOW_FAR_METRIC], "f4").tobytes(),
                                                 dtype="f4")
        return self._dummy

    def draw(self, layout: LightLayout, casters, tiles: list[int] | None = None):
        """Draw ``tiles`` (atlas tile indices; None = all, clearing the whole atlas)."""
        self._target.ensure(*layout.atlas_size)
        ctx = self.param.ctx
        prog = self.param.programs.program("shadow.vert", "shadow.frag")
        u = layout.tile_uniforms()
        slots = MAX_SHADOW_TILES
        set_uniforms(prog, u)
        with self.param.timed_pass("shadow"), tile_clipping(ctx):
            if tiles is None:
                self._target.begin((SHADOW_FAR_METRIC, 0.0, 0.0, 0.0), 1.0)
            else:
                self._target.fbo.use()
                self._target.fbo.viewport = (0, 0, *self._target.size)
                for t in tiles:   # scissored clears: the other tiles keep their maps
                    self._target.fbo.clear(SHADOW_FAR_METRIC, 0.0, 0.0, 0.0, depth=1.0,
                                           viewport=layout.tile_rect(t))
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.depth_func = "<"
            drawn = list(range(len(layout.tiles))) if tiles is None else list(tiles)
            for mesh in self._batches.draws(casters):
                proxy, proxied = self._proxy_tiles(mesh, layout, drawn)
                groups = ((proxy.budget if proxy else 0, proxied),
                          (0, [t for t in drawn if t not in proxied]))
                for budget, group in groups:
                    if group:
                        set_uniforms(prog, {"u_tile_count": len(group),
                                            "u_draw_tiles": group + [0] * (slots - len(group))})
                        mesh.draw(prog, instances=len(group), proxy=budget)
                self.param.stats.shadow_proxy_tiles += len(proxied)

    def _proxy_tiles(self, mesh, layout: LightLayout, tiles: list[int]):
        """(the caster's shadow proxy or None, the tiles whose footprint allows it)."""
        if self._batches.merged(mesh):
            return None, []                     # small prims, merged: no decimated level
        proxy = mesh.ensure_proxy(self.param, self.param.settings.shadow_proxy_triangles)
        if proxy is None:
            return None, []
        error = proxy.error * _max_scale(mesh.data)
        lo, hi = mesh.data.world_bounds()
        centre, radius = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo)) / 2.0
        allowed = []
        for t in tiles:
            index = layout.tiles[t][0]
            light, texel = layout.lights[index], layout.tile_texels[t]
            if not kind_of(light).directional:          # world units per unit distance
                texel *= max(float(np.linalg.norm(light.position - centre)) - radius,
                             radius * 1e-3)
            if error <= SHADOW_PROXY_MAX_TEXELS * texel:
                allowed.append(t)
        return proxy, allowed

    def release(self):
        self._keys = ()
        self._peel.release()
        self._batches.release()
        self._target.release()
        if self._dummy is not None:
            self._dummy.release()
            self._dummy = None


def _max_scale(data) -> float:
    """Largest linear scale of the mesh's world transforms (the proxy error is in object units)."""
    mats = [data.world_from_object] if data.instance_transforms is None else \
        [data.world_from_object @ m for m in data.instance_transforms]
    return max(float(np.linalg.norm(m[:3, :3], axis=0).max()) for m in mats)
