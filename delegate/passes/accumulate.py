"""Accumulation pass (Banterle & Chalmers 2006, step 1) for one translucent prim.

Capture: six 90° cameras at the accumulation point x_a (setting ``accumulationPoint``:
the prim's world bounding-box centre, its area-weighted surface centroid, or that centroid
weighted by the unshadowed irradiance Σ E·max(n·L, 0); ``accumulation_point``), GL cube-face
order, depth test GREATER from a cleared 0 so each texel keeps the *outermost* surface
along its direction (for a convex prim, the only one). One row-band per light in a
6N × N·L RGBA32F atlas (the layout ``sh_project`` reads), filled by one instanced
draw of the prim (or its decimated proxy): instances = 6 faces × L bands × instances.
What a texel stores is documented in ``glsl/accumulate.frag``.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms, tile_clipping
from ..render.camera_math import frustum_matrix
from ..shading.sh import face_view_matrix

# Near plane of the face cameras as a fraction of the prim's bounding radius.
FACE_NEAR_FRACTION = 1e-4


def surface_centroid(mesh_data, lights=None) -> np.ndarray | None:
    """World-space area-weighted centroid of the prim's triangles (every instance);
    with ``lights``, each triangle is also weighted by Σ_l E_l·max(n·L_l, 0) (distant:
    mean irradiance; sphere/point: mean intensity / r²; other lights ignored). None when
    the weights vanish (no area, or nothing lit)."""
    from ..snapshot import LightType
    pts = np.asarray(mesh_data.points, np.float64)
    idx = np.asarray(mesh_data.indices, np.int64)
    if len(idx) == 0:
        return None
    mats = [mesh_data.world_from_object] if mesh_data.instance_transforms is None else \
        [mesh_data.world_from_object @ m for m in mesh_data.instance_transforms]
    num, den = np.zeros(3), 0.0
    for m in mats:
        w = pts @ m[:3, :3].T + m[:3, 3]
        a, b, c = w[idx[:, 0]], w[idx[:, 1]], w[idx[:, 2]]
        cross = np.cross(b - a, c - a)                     # 2·area·n (CCW = outward)
        weight = 0.5 * np.linalg.norm(cross, axis=1)
        centres = (a + b + c) / 3.0
        if lights is not None:
            normal = cross / np.maximum(2.0 * weight, 1e-30)[:, None]
            lit = np.zeros(len(idx))
            for light in lights:
                if light.light_type in (LightType.DISTANT, LightType.CAMERA):
                    lit += float(np.mean(light.irradiance)) * np.maximum(normal @ light.to_light, 0)
                elif light.light_type == LightType.SPHERE:
                    to = light.position - centres
                    r2 = np.maximum((to * to).sum(axis=1), 1e-30)
                    cos = (normal * to).sum(axis=1) / np.sqrt(r2)
                    lit += float(np.mean(light.intensity)) * np.maximum(cos, 0.0) / r2
            weight = weight * lit
        num += (weight[:, None] * centres).sum(axis=0)
        den += float(weight.sum())
    return num / den if den > 0.0 else None


def accumulation_point(mesh_data, mode: str, lights=()) -> np.ndarray:
    """x_a for ``mode`` (settings.ACCUMULATION_POINTS); inside the world bounding box."""
    lo, hi = mesh_data.world_bounds()
    point = None
    if mode == "lit_centroid":
        point = surface_centroid(mesh_data, lights)
    if mode in ("centroid", "lit_centroid") and point is None:
        point = surface_centroid(mesh_data)
    return (lo + hi) / 2.0 if point is None else np.clip(point, lo, hi)


def face_clip_matrices(centre: np.ndarray, radius: float) -> np.ndarray:
    """(6, 4, 4) clip_from_world of the six face cameras at ``centre``."""
    translate = np.eye(4)
    translate[:3, 3] = -np.asarray(centre, dtype=np.float64)
    proj = frustum_matrix(-1, 1, -1, 1, radius * FACE_NEAR_FRACTION, radius * 2.02)
    return np.stack([proj @ face_view_matrix(f) @ translate for f in range(6)])


class AccumulatePass:
    """Owns the cube atlas; ``run`` leaves it filled for the SH projection."""

    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (4,))

    @property
    def atlas(self) -> moderngl.Texture | None:
        return self._target.textures[0] if self._target.textures else None

    def run(self, mesh, layout, shadow_atlas: moderngl.Texture, ior: float):
        n = self.param.settings.cube_face_size
        bands = max(len(layout.lights), 1)
        self._target.ensure(6 * n, n * bands)
        lo, hi = mesh.data.world_bounds()
        # x_a lies in the box, so every surface point is within its diagonal 2·radius
        radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
        centre = accumulation_point(mesh.data, self.param.settings.accumulation_point,
                                    layout.lights)
        ctx = self.param.ctx
        prog = self.param.programs.program("accumulate.vert", "accumulate.frag")
        uniforms = layout.uniforms()
        uniforms.update({
            "u_face_clip_from_world": np.stack([m.T for m in face_clip_matrices(centre, radius)]
                                               ).astype("f4").tobytes(),
            "u_band_count": bands, "u_ior": float(ior), "u_shadow_atlas": 0,
            "u_shadow_bias_texels": self.param.settings.shadow_bias_texels,
            "u_shadow_pcf": self.param.settings.shadow_pcf})
        set_uniforms(prog, uniforms)
        use_proxy = mesh.ensure_proxy(self.param, self.param.settings.proxy_triangles)
        with self.param.timed_pass("accumulate"), tile_clipping(ctx):
            self._target.begin((0.0, 0.0, 0.0, 0.0), 0.0)  # depth 0: GREATER keeps outermost
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.depth_func = ">"
            shadow_atlas.use(0)
            mesh.draw(prog, instances=6 * bands, proxy=use_proxy)
        ctx.depth_func = "<"
        return centre

    def release(self):
        self._target.release()
