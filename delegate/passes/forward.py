"""Forward pass: the camera view into five float attachments (color, direct,
translucency, normal, aux = thickness/depth/primId/coverage) at ``pixel_samples``²
supersampling, then box-filtered down to the image on readback.

Filtering: colour-like AOVs are box-averaged (premultiplied colour stays consistent at
silhouettes); ``depth`` is the nearest sample, ``primId`` the sample nearest the pixel
centre's top-left (ids are never averaged), ``thickness`` the coverage-weighted mean.
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..gl.targets import RenderTarget
from ..gl.uniforms import mat4_bytes, set_uniforms
from ..render.textures import TextureCache, fit_arrays
from ..render.frame import AOV_CHANNELS
from ..shading.attenuation import mode_id as attenuation_mode_id
from .thickness_peel import THICKNESS_ATLAS_UNIT
from ..shading.optics import mode_id as refraction_mode_id
from ..snapshot import Projection

ATTACHMENTS = ("color", "direct", "translucency", "normal", "aux")
NO_PRIM = -1.0
FAR_DEPTH = 1.0


class ForwardPass:
    def __init__(self, param):
        self.param = param
        self._target = RenderTarget(param.ctx, (4,) * len(ATTACHMENTS))
        self._empty_sh = None
        self._textures = TextureCache(param)   # UsdUVTexture images, decoded once per file

    def run(self, draws, view, layout, shadow_atlas, width: int, height: int, aovs) -> dict:
        """``draws``: list of (GpuMesh, MaterialData|None, sh_buffer|None). Returns the
        supersampled attachments as float32 arrays (row 0 = top)."""
        s = self.param.settings.pixel_samples
        self._target.ensure(width * s, height * s)
        ctx = self.param.ctx
        prog = self.param.programs.program("forward.vert", "forward.frag",
                                           {"SH_ORDER": self.param.settings.sh_order})
        set_uniforms(prog, {**layout.uniforms(), **self._frame_uniforms(view, layout)})
        with self.param.timed_pass("forward"):
            self._target.begin((0.0, 0.0, 0.0, 0.0), 1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            shadow_atlas.use(0)
            for mesh, material, sh_buffer in _blended_last(draws, view):
                self._draw_one(prog, mesh, material, sh_buffer)
            ctx.disable(moderngl.CULL_FACE)
            ctx.disable(moderngl.BLEND)
            ctx.depth_mask = True
            self._textures.unbind()
        wanted = attachments_for(aovs)
        return {name: self._read(tex, width * s, height * s)
                for name, tex in zip(ATTACHMENTS, self._target.textures) if name in wanted}

    def _frame_uniforms(self, view, layout) -> dict:
        st = self.param.settings
        cam = view.camera
        eye = cam.world_from_camera[:3, 3]
        fwd = -cam.world_from_camera[:3, 2]
        return {
            "u_clip_from_world": mat4_bytes(view.clip_from_world), "u_eye": tuple(eye),
            "u_view_dir": tuple(fwd / np.linalg.norm(fwd)),
            "u_orthographic": cam.projection == Projection.ORTHOGRAPHIC,
            "u_ambient": tuple(float(x) for x in layout.ambient), "u_shadow_atlas": 0,
            "u_shadow_bias_texels": st.shadow_bias_texels, "u_shadow_pcf": st.shadow_pcf,
            "u_attenuation_mode": attenuation_mode_id(st.attenuation),
            "u_refraction_mode": refraction_mode_id(st.refraction),
            "u_exit_cosine": st.exit_cosine,
            "u_peeled_thickness": st.peeled_thickness,
            "u_thickness_atlas": THICKNESS_ATLAS_UNIT,   # bound by the Renderer
            # cube_texel "radiance": texels hold (1−F)·E·cos/π (see settings.py)
            "u_translucency_scale": st.translucency_scale
            * (1.0 / np.pi if st.cube_texel == "radiance" else 1.0),
        }

    def _draw_one(self, prog, mesh, material, sh_buffer):
        data = mesh.data
        surf = material.surface if material is not None else None
        trans = material.translucent if material is not None else None
        u = {"u_prim_id": float(mesh.prim_id), "u_double_sided": data.double_sided}
        if surf is None:
            u.update({"u_use_vertex_color": True, "u_diffuse": (1.0, 1.0, 1.0),
                      "u_emissive": (0.0, 0.0, 0.0), "u_opacity": 1.0, "u_has_specular": False,
                      "u_metallic": 0.0, "u_specular_workflow": False, "u_ior": 1.5,
                      "u_roughness": 1.0, "u_specular": (0.0, 0.0, 0.0)})
        else:
            u.update({"u_use_vertex_color": surf.diffuse_from_display_color,
                      "u_diffuse": tuple(surf.diffuse_color), "u_emissive": tuple(surf.emissive_color),
                      "u_specular": tuple(surf.specular_color),
                      "u_specular_workflow": surf.use_specular_workflow,
                      "u_metallic": surf.metallic, "u_roughness": surf.roughness,
                      "u_opacity": surf.opacity, "u_ior": surf.ior, "u_has_specular": trans is None})
        use_trans = trans is not None and sh_buffer is not None
        u["u_translucent"] = use_trans
        if trans is not None:
            u.update({"u_diffuse": tuple(trans.diffuse_color) if surf is None else u["u_diffuse"],
                      "u_use_vertex_color": False, "u_ior": trans.ior,
                      "u_sigma_s": tuple(float(x) for x in trans.sigma_s_scene),
                      "u_sigma_a": tuple(float(x) for x in trans.sigma_a_scene)})
        # textures, masked and blended opacity (blended: premultiplied over, no depth write)
        blended = surf is not None and surf.blended
        u.update(fit_arrays(prog, self._textures.bind(surf)), u_blended=blended,
                 u_opacity_threshold=surf.opacity_threshold if surf is not None else 0.0)
        set_uniforms(prog, u)
        (sh_buffer or self._empty_sh_buffer()).bind_to_storage_buffer(1)
        ctx = self.param.ctx
        if blended:
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        else:
            ctx.disable(moderngl.BLEND)
        ctx.depth_mask = not blended
        if data.double_sided:
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = "back"
            ctx.front_face = "cw" if np.linalg.det(data.world_from_object[:3, :3]) < 0 else "ccw"
        mesh.draw(prog)
        ctx.front_face = "ccw"

    def _empty_sh_buffer(self):
        if self._empty_sh is None:
            self._empty_sh = self.param.ctx.buffer(reserve=16 * 9)
        return self._empty_sh

    @staticmethod
    def _read(tex, width, height) -> np.ndarray:
        arr = np.frombuffer(tex.read(), dtype=np.float32).reshape(height, width, 4)
        return arr[::-1]

    def release(self):
        self._target.release()
        self._textures.release()
        if self._empty_sh is not None:
            self._empty_sh.release()
            self._empty_sh = None


def _blended_last(draws, view):
    """Opaque draws first (as given), then blended ones back to front by box centre."""
    eye = view.camera.world_from_camera[:3, 3]
    def distance(draw):
        lo, hi = draw[0].data.world_bounds()
        return -float(np.linalg.norm((lo + hi) / 2.0 - eye))
    blended = [d for d in draws if d[1] is not None and d[1].surface.blended]
    return [d for d in draws if not (d[1] is not None and d[1].surface.blended)] + \
        sorted(blended, key=distance)


def attachments_for(aovs) -> set[str]:
    """Attachments to read back for these AOVs (aux carries coverage for the scalar ones)."""
    wanted = {a for a in aovs if a in ATTACHMENTS}
    if any(a in ("depth", "primId", "thickness") for a in aovs):
        wanted.add("aux")
    return wanted


def resolve(samples: dict, pixel_samples: int, aovs) -> dict[str, np.ndarray]:
    """Supersampled attachments → requested AOVs at image resolution."""
    s = pixel_samples
    def blocks(a):
        h, w, c = a.shape
        return a.reshape(h // s, s, w // s, s, c)
    aux = blocks(samples["aux"]) if "aux" in samples else None  # coverage 0 where empty
    out = {}
    for name in aovs:
        if name in ("color", "direct", "translucency", "normal"):
            arr = blocks(samples[name]).mean(axis=(1, 3))
            out[name] = arr[..., : AOV_CHANNELS[name]]
        elif name == "depth":
            depth = np.where(aux[..., 3] > 0, aux[..., 1], FAR_DEPTH)
            out[name] = depth.min(axis=(1, 3))[..., None]
        elif name == "primId":
            ids = np.where(aux[..., 3] > 0, aux[..., 2], NO_PRIM)
            out[name] = ids[:, 0, :, 0][..., None]
        elif name == "thickness":
            t = (aux[..., 0] * aux[..., 3]).sum(axis=(1, 3))
            out[name] = (t / np.maximum(aux[..., 3].sum(axis=(1, 3)), 1e-12))[..., None]
    if "normal" in out:
        n = out["normal"]
        norm = np.linalg.norm(n, axis=2, keepdims=True)
        out["normal"] = np.where(norm > 0, n / np.maximum(norm, 1e-12), 0.0)
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in out.items()}
