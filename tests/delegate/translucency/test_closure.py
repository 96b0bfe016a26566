"""The interreflection closure in the Renderer (real EGL): each prim's mean self-view F
comes from the plan's measure (0 on a convex prim), and the forward pass scales the
gathered bounce by Σ(ρF)ⁿ = 1/(1 − ρF) (include/translucency_tsm.glsl; the numpy twin's
series is tests/delegate/shading/test_tsm.py)."""

import dataclasses

import numpy as np
import pytest
import trimesh

from delegate.bench import scenes as S
from delegate.geometry.camera_math import look_at
from delegate.shading.medium import surface_albedo
from delegate.shading.tsm import interreflection_closure
from delegate.snapshot import CameraData, Projection, SceneSnapshot

pytestmark = pytest.mark.gl
RENDER_DEFAULTS = {"quality": "final"}


def _stage(tm, preset="marble", light_deg=40.0):
    """One mesh (millimetres) under a distant light ``light_deg`` from the view."""
    mesh = S.triangle_mesh("/World/p", tm)
    eye = np.array([0.0, 25.0, 150.0])
    cam = CameraData("/cam", look_at(eye, [0, 0, 0], [0, 1, 0]), Projection.PERSPECTIVE,
                     50.0, 100.0 * 36.0 / 152.0, 100.0 * 36.0 / 152.0, near=1.0, far=2000.0)
    material = S.translucent_material(preset)
    material = dataclasses.replace(material, translucent=dataclasses.replace(
        material.translucent, mm_per_unit=1.0))
    return SceneSnapshot("<closure>", 0.0, 0.001, "Y", (mesh,), (S.light_towards(light_deg),),
                         {material.prim_path: material}, {cam.prim_path: cam}), cam, material


def test_a_convex_prim_has_no_self_view_and_a_large_torus_sees_itself(renderer_factory):
    r = renderer_factory(width=48, pixel_samples=1)
    views = {}
    for name, tm in (("sphere", trimesh.creation.icosphere(subdivisions=3, radius=15.0)),
                     ("torus", trimesh.creation.torus(major_radius=14.0, minor_radius=6.0)),
                     # under 2 diffusion lengths of marble (~8.5 mm) in radius: the kernel
                     # carries the light between its parts, so no closure either
                     ("small torus", trimesh.creation.torus(major_radius=5.0,
                                                            minor_radius=2.0))):
        snap, cam, _ = _stage(tm)
        views[name] = r.render(snap, cam).stats["plans"]["/World/p"]["self_view"]
    assert views["sphere"] == 0.0
    assert 0.05 < views["torus"] < 0.6, views
    assert views["small torus"] == 0.0, views


def test_the_bounce_is_scaled_by_the_closure_of_the_prims_self_view(renderer_factory):
    """The image change from F = 0 grows as (k(F) − 1) per channel, k = 1/(1 − ρF): the
    closure multiplies the bounce and nothing else."""
    snap, cam, material = _stage(trimesh.creation.torus(major_radius=14.0, minor_radius=6.0))
    rho = np.asarray(surface_albedo(material.translucent), float)
    r = renderer_factory(width=64, pixel_samples=1)
    plan_of = r.planner.plan
    images = {}
    for f in (0.0, 0.3, 0.6):                  # the plan's measured F replaced by f
        r.planner.plan = lambda *a, f=f: {p: dataclasses.replace(q, self_view=f)
                                          for p, q in plan_of(*a).items()}
        images[f] = r.render(snap, cam)["color"][..., :3].astype(np.float64)
    added = {f: (images[f] - images[0.0]).sum(axis=(0, 1)) for f in (0.3, 0.6)}
    assert np.all(added[0.3] > 1e-3 * images[0.0].sum(axis=(0, 1)))   # the bounce shows
    expect = (interreflection_closure(rho, 0.6) - 1.0) / (interreflection_closure(rho, 0.3) - 1.0)
    assert np.allclose(added[0.6] / added[0.3], expect, rtol=0.02), (added, expect)
