"""The size sweep's claim that CI checks against a cached reference: at centimetre scale
(a back-lit marble sphere of radius 20 mm, σ_t·d up to ~88) single scattering (``sigma_t``)
predicts no glow while the path-traced reference has one, and the default ``diffusion``
mapping with the exit cosine reproduces its level within a small factor."""

import numpy as np
import pytest

from delegate.bench.reference_cases import case_snapshot
from delegate.bench.sizes import backlit_metrics
from delegate.reference import metrics as M
from delegate.settings import RenderSettings

# the translucency model's own passes, not the per-prim plan (tests/delegate/translucency)
RENDER_DEFAULTS = {"quality": "final"}

CASE = "sphere_20mm_back_marble"


def test_defaults_are_the_measured_best():
    s = RenderSettings()
    assert s.attenuation == "diffusion" and s.exit_cosine


@pytest.mark.gl
def test_centimetre_glow_needs_the_diffusion_mapping(cached_reference, renderer_factory):
    ref, _ = cached_reference(CASE)
    snap, cam, light = case_snapshot(CASE)
    out = {}
    for mode in ("sigma_t", "diffusion"):
        f = renderer_factory(width=32, pixel_samples=3, attenuation=mode,
                             translucency_model="banterle").render(
            snap, cam, aovs=("color", "normal", "direct", "thickness"))
        mask = M.regions(f["color"][..., 3], f["normal"], light.to_light)["backlit"]
        img = f["color"][..., :3].astype(np.float64)
        trans = img - f["direct"][..., :3]
        out[mode] = backlit_metrics(img, trans, ref.image, ref.half_a, ref.half_b, mask,
                                    f["thickness"][..., 0])
    # measured (32², 256 spp): mean ratio sigma_t 0 (e^(−88)), diffusion 2.19/1.73/2.33;
    # profile error 10.7 vs 0.59; the reference's own |ln ratio| noise 0.15
    assert out["diffusion"]["ratio_noise"] < 0.3      # the glow level is measurable
    assert max(out["sigma_t"]["ratio"]) < 1e-3, out
    assert all(0.25 < r < 4.0 for r in out["diffusion"]["ratio"]), out
    assert out["diffusion"]["profile_error"] < 0.25 * out["sigma_t"]["profile_error"], out
