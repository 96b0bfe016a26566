"""Jensen 2001 presets, the synthetic jade flag, and the authored material network."""

import pytest
from pxr import UsdGeom

from delegate.shading.presets import (
    PRESETS,
    author_translucent_material,
    diffuse_reflectance,
)

from .usd_helpers import mesh_of, quad, snapshot


def test_measured_values_and_synthetic_flag():
    assert set(PRESETS) == {"marble", "skin1", "skin2", "wholemilk", "skimmilk", "ketchup",
                            "apple", "potato", "cream", "jade"}
    assert PRESETS["marble"].sigma_s == (2.19, 2.62, 3.00)
    assert PRESETS["ketchup"].sigma_a == (0.061, 0.97, 1.45)
    assert PRESETS["jade"].synthetic and "synthetic" in PRESETS["jade"].source
    assert not any(p.synthetic for name, p in PRESETS.items() if name != "jade")
    assert all(p.ior == 1.3 for p in PRESETS.values())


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
