"""Accumulation pass (Banterle & Chalmers 2006, step 1) for one translucent prim.

Capture: six 90° cameras at the accumulation point x_a (setting ``accumulationPoint``, see
:func:`accumulation_point`: the prim's world bounding-box centre, its area-weighted surface
centroid, that centroid moved into the medium, or the centroid weighted by the unshadowed
irradiance), GL cube-face order, depth test GREATER from a cleared 0 so each texel keeps
the *outermost* surface along its direction (for a convex prim, the only one). One row-band per light in a
6N × N·L RGBA32F atlas (the layout ``sh_project`` reads), filled by one instanced
draw of the prim (or its decimated proxy): instances = 6 faces × L bands × instances.
What a texel stores is documented in ``glsl/accumulate.frag``.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..geometry.camera_math import frustum_matrix
from ..gl.bindings import Unit
from ..gl.targets import RenderTarget
from ..gl.uniforms import set_uniforms, tile_clipping
from ..lighting.kinds import kind_of
from ..shading.sh import face_view_matrix

# Near plane of the face cameras as a fraction of the prim's bounding radius.
FACE_NEAR_FRACTION = 1e-4


def world_triangles(mesh_data) -> np.ndarray:
    """(T·instances, 3, 3) world-space triangle corners of the prim."""
    pts = np.asarray(mesh_data.points, np.float64)
    idx = np.asarray(mesh_data.indices, np.int64)
    mats = [mesh_data.world_from_object] if mesh_data.instance_transforms is None else \
        [mesh_data.world_from_object @ m for m in mesh_data.instance_transforms]
    return np.concatenate([(pts @ m[:3, :3].T + m[:3, 3])[idx] for m in mats]) if len(idx) \
        else np.zeros((0, 3, 3))


def surface_centroid(tris: np.ndarray, lights=None) -> np.ndarray | None:
    """Area-weighted centroid of world triangles ``tris``; with ``lights``, each triangle
    is also weighted by Σ_l E_l·max(n·L_l, 0) (each light's own sample at the triangle's
    centre, its mean over RGB; ambient lights ignored; unshadowed). None when the weights
    vanish."""
    if len(tris) == 0:
        return None
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    cross = np.cross(b - a, c - a)                     # 2·area·n (CCW = outward)
    weight = 0.5 * np.linalg.norm(cross, axis=1)
    centres = (a + b + c) / 3.0
    if lights is not None:
        normal = cross / np.maximum(2.0 * weight, 1e-30)[:, None]
        lit = np.zeros(len(tris))
        for light, to, e in _samples(lights, centres):
            lit += e.mean(axis=1) * np.maximum((normal * to).sum(axis=1), 0.0)
        weight = weight * lit
    den = float(weight.sum())
    return (weight[:, None] * centres).sum(axis=0) / den if den > 0.0 else None


def _samples(lights, x):
    """(light, to_light, irradiance) at points ``x`` of every non-ambient light (the light
    registry's numpy twins of the GLSL samples)."""
    for light in lights:
        kind = kind_of(light)
        if not kind.ambient:
            yield (light, *kind.sample(light, x))


def ray_hits(tris: np.ndarray, origin, direction) -> np.ndarray:
    """Sorted distances t > 0 where the ray crosses triangles ``tris`` (Möller–Trumbore)."""
    a = tris[:, 0]
    e1, e2 = tris[:, 1] - a, tris[:, 2] - a
    p = np.cross(direction, e2)
    det = (e1 * p).sum(axis=1)
    ok = np.abs(det) > 1e-12 * np.maximum((e1 * e1).sum(axis=1), 1e-30)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = (s * p).sum(axis=1) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = (q * e2).sum(axis=1) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.sort(t[hit])


def light_direction(lights, point) -> np.ndarray | None:
    """Irradiance-weighted mean direction from ``point`` towards the non-ambient
    lights (each its own sample), or None."""
    total = np.zeros(3)
    for light, to, e in _samples(lights, np.asarray(point, float)[None]):
        total += float(e[0].mean()) * to[0]
    norm = float(np.linalg.norm(total))
    return total / norm if norm > 0.0 else None


def move_inside(tris: np.ndarray, point: np.ndarray, lights) -> np.ndarray:
    """``point`` if the medium encloses it (odd crossings along the ray towards the light),
    else the middle of the first chord through the medium along that ray (or along the
    opposite ray when the first misses); unchanged when both miss."""
    d = light_direction(lights, point)
    if d is None:
        d = np.array([0.0, 0.0, 1.0])
    for direction in (d, -d):
        t = ray_hits(tris, point, direction)
        if len(t) % 2 == 1:
            return point                        # inside
        if len(t) >= 2:
            return point + direction * (t[0] + t[1]) / 2.0
    return point


def accumulation_point(mesh_data, mode: str, lights=()) -> np.ndarray:
    """x_a for ``mode`` (settings.ACCUMULATION_POINTS), clamped into the world bounding box:

    * ``bbox_centre``: the centre of the prim's world AABB (the sketch's reading);
    * ``centroid``: the area-weighted surface centroid;
    * ``centroid_inside``: the centroid, moved to the middle of the first chord through the
      medium along the ray towards the light when it lies outside (concave shapes);
    * ``lit_centroid``: the centroid weighted by the unshadowed irradiance (``centroid``
      when nothing faces a light)."""
    lo, hi = mesh_data.world_bounds()
    if mode == "bbox_centre":
        return (lo + hi) / 2.0
    tris = world_triangles(mesh_data)
    point = surface_centroid(tris, lights) if mode == "lit_centroid" else None
    if point is None:
        point = surface_centroid(tris)
    if point is None:
        return (lo + hi) / 2.0
    if mode == "centroid_inside":
        point = move_inside(tris, point, lights)
    return np.clip(point, lo, hi)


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

    def centre(self, mesh, layout) -> np.ndarray:
        """x_a of this prim for these lights (setting ``accumulationPoint``)."""
        return accumulation_point(mesh.data, self.param.settings.accumulation_point,
                                  layout.lights)

    def run(self, mesh, layout, shadow_atlas: moderngl.Texture, ior: float, centre,
            bands: range | None = None, face_size: int | None = None,
            proxy_triangles: int | None = None):
        """Fill the atlas bands of ``bands`` (contiguous light indices; None = all) with
        cube faces of ``face_size``² texels (default ``cubeFaceSize``), drawing the prim's
        proxy of ``proxy_triangles`` (default ``proxyTriangles``)."""
        n = face_size or self.param.settings.cube_face_size
        budget = self.param.settings.proxy_triangles if proxy_triangles is None \
            else proxy_triangles
        band_count = max(len(layout.lights), 1)
        bands = bands if bands is not None else range(band_count)
        self._target.ensure(6 * n, n * band_count)
        lo, hi = mesh.data.world_bounds()
        # x_a lies in the box, so every surface point is within its diagonal 2·radius
        radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
        ctx = self.param.ctx
        prog = self.param.programs.program("accumulate.vert", "accumulate.frag")
        uniforms = layout.uniforms()
        uniforms.update({
            "u_face_clip_from_world": np.stack([m.T for m in face_clip_matrices(centre, radius)]
                                               ).astype("f4").tobytes(),
            "u_band_count": band_count, "u_first_band": bands.start,
            "u_drawn_bands": len(bands), "u_ior": float(ior), "u_shadow_atlas": 0,
            "u_shadow_bias_texels": self.param.settings.shadow_bias_texels,
            "u_shadow_pcf": self.param.settings.shadow_pcf})
        set_uniforms(prog, uniforms)
        proxy = mesh.ensure_proxy(self.param, budget)
        with self.param.timed_pass("accumulate"), tile_clipping(ctx):
            self._target.fbo.use()
            self._target.fbo.viewport = (0, 0, 6 * n, n * band_count)
            # depth 0: GREATER keeps the outermost surface; only the drawn bands' rows
            self._target.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=0.0,
                                   viewport=(0, bands.start * n, 6 * n, len(bands) * n))
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.depth_func = ">"
            shadow_atlas.use(Unit.SHADOW_ATLAS)
            mesh.draw(prog, instances=6 * len(bands), proxy=proxy.budget if proxy else 0)
        ctx.depth_func = "<"
        return centre

    def release(self):
        self._target.release()
