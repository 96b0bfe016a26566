"""Accumulation pass (Banterle & Chalmers 2006, step 1) for one translucent prim.

Capture: six 90° cameras at the prim's world bounding-box centre x_a, GL cube-face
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
        centre, radius = (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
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
