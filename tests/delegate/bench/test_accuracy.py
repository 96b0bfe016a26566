"""The accuracy suite's claims that CI checks against the cached references."""

import numpy as np
import pytest

from delegate.bench.accuracy import fit_scale
from delegate.bench.reference_cases import case_snapshot
from delegate.bench.report import pareto_front
from delegate.reference import metrics as M


@pytest.mark.gl
@pytest.mark.parametrize("material", ["skin1", "marble"])
def test_models_beat_direct_only_on_the_backlit_sphere(cached_reference, renderer_factory,
                                                        material):
    name = f"sphere_back_{material}"
    ref, _ = cached_reference(name)
    snap, cam, light = case_snapshot(name)
    errors = {}
    for method, settings in (("direct", {"translucency": False}), ("default", {}),
                             ("seed", {"translucency_model": "banterle"})):
        f = renderer_factory(width=64, pixel_samples=3, **settings).render(
            snap, cam, aovs=("color", "normal"))
        mask = M.regions(f["color"][..., 3], f["normal"], light.to_light)["backlit"]
        errors[method] = M.relmse(f["color"][..., :3], ref.image, mask)
    # measured (64², 256 spp; defaults diffusion + exit cosine): skin1 0.047 vs 0.339,
    # marble 0.145 vs 0.207 (sigma_t without the cosine: 0.031, 0.134)
    for model in ("default", "seed"):
        assert errors[model] < 0.8 * errors["direct"], errors
        assert errors[model] > 4 * ref.noise_relmse   # the comparison is above the noise floor


def test_pareto_front():
    pts = [(1, 5), (2, 3), (3, 4), (4, 1), (0.5, 9)]
    assert sorted(pareto_front(pts)) == [0, 1, 3, 4]


def test_fit_scale_recovers_a_known_scale():
    rng = np.random.default_rng(0)
    base = rng.random((8, 8, 3))
    trans = rng.random((8, 8, 3))
    ref = base + 0.3 * trans
    k, err = fit_scale(base, trans, ref, np.ones((8, 8), bool))
    assert k == pytest.approx(0.3) and err == pytest.approx(0.0, abs=1e-12)
