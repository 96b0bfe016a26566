"""trimesh → USD import: mesh, main_cam framing it, a light, optional material."""

import numpy as np
import pytest

from delegate.errors import StageOpenError
from delegate.settings import RenderSettings
from delegate.usd import find_camera, open_stage
from delegate.usd.mesh_import import import_mesh
from tests.conftest import require_module

from .usd_helpers import snapshot


def test_import_ply_with_preset(tmp_path):
    trimesh = require_module("trimesh")
    src = tmp_path / "box.ply"
    trimesh.creation.box(extents=(2, 4, 6)).export(str(src))
    out = tmp_path / "box.usda"
    assert import_mesh(str(src), str(out), preset="marble", meters_per_unit=0.001) == "/World/mesh"
    stage = open_stage(str(out))
    snap = snapshot(stage, strict=True)
    assert snap.meters_per_unit == 0.001 and len(snap.lights) == 1
    mesh = snap.meshes[0]
    assert np.allclose(mesh.points.max(0) - mesh.points.min(0), [2, 4, 6])
    assert snap.materials[mesh.material_path].translucent.mm_per_unit == pytest.approx(1.0)
    cam = find_camera(stage, None, RenderSettings())
    assert cam.prim_path == "/World/main_cam" and cam.focal_length == pytest.approx(5.0)


def test_missing_mesh_file(tmp_path):
    with pytest.raises(StageOpenError, match="nope.ply"):
        import_mesh(str(tmp_path / "nope.ply"), str(tmp_path / "x.usda"))
