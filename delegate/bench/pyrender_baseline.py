"""pyrender as the speed baseline of the plain direct-light pass (optional dependency:
``pip install ".[bench]"``, run with ``PYOPENGL_PLATFORM=egl``).

Equal work: the same mesh, camera, image size and one distant light; one sample per
pixel (pyrender's 4× MSAA renderbuffers are allocated with 0 samples), no shadow map,
colour and depth read back. Both renderers live in this process on their own EGL
contexts; ``render`` makes pyrender's current and restores the previous one.
"""

from __future__ import annotations

import os

import numpy as np


def unavailable() -> str | None:
    """Why pyrender cannot run here, or None."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if os.environ["PYOPENGL_PLATFORM"] != "egl":
        return f"PYOPENGL_PLATFORM={os.environ['PYOPENGL_PLATFORM']} (the bench needs egl)"
    try:
        import pyrender  # noqa: F401
    except Exception as e:  # noqa: BLE001 (ImportError, or whatever PyOpenGL raises without EGL)
        return f"pyrender not importable ({type(e).__name__}: {e}); pip install '.[bench]'"
    return None


class PyrenderFrame:
    """One pyrender scene: ``render()`` draws and reads back one frame."""

    def __init__(self, tm, camera, to_light, irradiance: float, size: int):
        import pyrender
        import pyrender.renderer as pr_renderer
        original = pr_renderer.glRenderbufferStorageMultisample

        def single_sample(target, samples, fmt, width, height):
            return original(target, 0, fmt, width, height)
        pr_renderer.glRenderbufferStorageMultisample = single_sample  # 1 sample, as ours
        self.scene = pyrender.Scene(ambient_light=np.zeros(3), bg_color=np.zeros(4))
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=(0.8, 0.8, 0.8, 1.0),
                                                      metallicFactor=0.0, roughnessFactor=1.0)
        self.scene.add(pyrender.Mesh.from_trimesh(tm, material=material, smooth=True))
        yfov = 2.0 * np.arctan(camera.vertical_aperture / 2.0 / camera.focal_length)
        self.scene.add(pyrender.PerspectiveCamera(yfov=yfov, aspectRatio=1.0,
                                                  znear=camera.near, zfar=camera.far),
                       pose=camera.world_from_camera)
        pose = np.eye(4)
        z = np.asarray(to_light, float) / np.linalg.norm(to_light)  # light looks down −z
        x = np.cross([0.0, 1.0, 0.0], z)
        x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0, 0])
        pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, np.cross(z, x), z
        self.scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=irradiance),
                       pose=pose)
        self.renderer = pyrender.OffscreenRenderer(size, size)
        self._flags = pyrender.RenderFlags.RGBA   # no SHADOWS_* flag: no shadow map

    def render(self):
        return self.renderer.render(self.scene, flags=self._flags)

    def close(self):
        self.renderer.delete()
