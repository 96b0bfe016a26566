"""Jensen 2001 presets, the synthetic jade flag, and the authored material network."""

import pytest
from pxr import UsdGeom

from delegate.shading.presets import PRESETS, diffuse_reflectance
from delegate.usd.authoring import author_translucent_material

from .usd_helpers import mesh_of, quad, snapshot

# Jensen et al. 2001, the table of measured parameters: σ_s′ and σ_a (mm⁻¹, R G B) and the
# diffuse reflectance R_d the paper lists beside them
JENSEN_TABLE = {
    "apple": ((2.29, 2.39, 1.97), (0.0030, 0.0034, 0.046), (0.85, 0.84, 0.53)),
    "chicken1": ((0.15, 0.21, 0.38), (0.015, 0.077, 0.19), (0.31, 0.15, 0.10)),
    "chicken2": ((0.19, 0.25, 0.32), (0.018, 0.088, 0.20), (0.32, 0.16, 0.10)),
    "cream": ((7.38, 5.47, 3.15), (0.0002, 0.0028, 0.0163), (0.98, 0.90, 0.73)),
    "ketchup": ((0.18, 0.07, 0.03), (0.061, 0.97, 1.45), (0.16, 0.01, 0.00)),
    "marble": ((2.19, 2.62, 3.00), (0.0021, 0.0041, 0.0071), (0.83, 0.79, 0.75)),
    "potato": ((0.68, 0.70, 0.55), (0.0024, 0.0090, 0.12), (0.77, 0.62, 0.21)),
    "skimmilk": ((0.70, 1.22, 1.90), (0.0014, 0.0025, 0.0142), (0.81, 0.81, 0.69)),
    "skin1": ((0.74, 0.88, 1.01), (0.032, 0.17, 0.48), (0.44, 0.22, 0.13)),
    "skin2": ((1.09, 1.59, 1.79), (0.013, 0.070, 0.145), (0.63, 0.44, 0.34)),
    "wholemilk": ((2.55, 3.21, 3.77), (0.0011, 0.0024, 0.014), (0.91, 0.88, 0.76)),
}
# the dipole R_d (eq. 5 at η 1.3) of every row lies within this of the paper's column: a
# mistyped coefficient (0.77 for 0.077) moves it far more; marble is the largest gap (0.05)
PAPER_RD_TOLERANCE = 0.06


def test_measured_values_and_synthetic_flag():
    assert set(PRESETS) == set(JENSEN_TABLE) | {"jade"}
    for name, (sigma_s, sigma_a, _) in JENSEN_TABLE.items():
        assert PRESETS[name].sigma_s == sigma_s, name
        assert PRESETS[name].sigma_a == sigma_a, name
    assert PRESETS["jade"].synthetic and "synthetic" in PRESETS["jade"].source
    assert not any(p.synthetic for name, p in PRESETS.items() if name != "jade")
    assert all(p.ior == 1.3 for p in PRESETS.values())


@pytest.mark.parametrize("name", sorted(JENSEN_TABLE))
def test_dipole_reflectance_matches_the_papers_column(name):
    sigma_s, sigma_a, paper_rd = JENSEN_TABLE[name]
    rd = diffuse_reflectance(sigma_s, sigma_a)
    assert max(abs(a - b) for a, b in zip(rd, paper_rd)) < PAPER_RD_TOLERANCE, (rd, paper_rd)


def test_diffuse_reflectance_limits():
    white = diffuse_reflectance((1.0,) * 3, (0.0,) * 3)
    black = diffuse_reflectance((0.0,) * 3, (1.0,) * 3)
    assert white[0] == pytest.approx(1.0) and black == (0.0, 0.0, 0.0)   # no absorption: all returns
    marble = PRESETS["marble"].diffuse_color
    assert marble[0] > marble[2] and all(0 < c < 1 for c in marble)


def test_authored_network_round_trips(stage):
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    quad(stage, "/q")
    author_translucent_material(stage, "/Looks/skin", "skin1", bind_to=["/q"])
    snap = snapshot(stage, strict=True)
    assert mesh_of(snap, "/q").material_path == "/Looks/skin"
    m = snap.materials["/Looks/skin"]
    assert m.translucent.sigma_s == pytest.approx(PRESETS["skin1"].sigma_s)
    assert m.translucent.sigma_a == pytest.approx(PRESETS["skin1"].sigma_a)
    assert m.translucent.mm_per_unit == pytest.approx(1.0)
    assert m.surface.diffuse_color == pytest.approx(PRESETS["skin1"].diffuse_color)


def test_unknown_preset():
    from delegate.shading.presets import resolve_preset
    with pytest.raises(ValueError, match="unknown translucent preset 'granite'"):
        resolve_preset("granite")
    assert resolve_preset({"sigmaS": (1, 1, 1), "sigmaA": (0, 0, 0)}).ior == 1.3
