"""The animated shots in delegate/scenes.py: the jade capsule deforms through UsdSkel every
frame; the marble fly-around changes only its camera."""

import numpy as np
from pxr import Usd

from delegate import scenes
from delegate.dirty import Dirty
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate


def _delegate(builder, tmp_path):
    path = tmp_path / "shot.usda"
    builder(path)
    return UsdSceneDelegate(Usd.Stage.Open(str(path)), RenderSettings(strict=True))


def test_jade_bend_deforms_every_frame(tmp_path):
    delegate = _delegate(scenes.jade_bend, tmp_path)
    snap, _ = delegate.sync(1.0)
    (capsule,) = snap.meshes
    assert capsule.prim_path == "/World/jade_bend/capsule" and capsule.triangle_count == 2048
    assert snap.material_of(capsule).is_translucent and "/World/main_cam" in snap.cameras
    tips = [capsule.points[:, 0].min()]
    for t in (2.0, 3.0, 4.0):
        snap, dirty = delegate.sync(t)
        assert dirty == {"/World/jade_bend/capsule": Dirty.POINTS | Dirty.NORMALS}
        tips.append(snap.meshes[0].points[:, 0].min())
    assert np.all(np.diff(tips) < 0)          # bending towards −x, further each frame
    delegate.close()


def test_marble_flyaround_moves_only_the_camera(tmp_path):
    delegate = _delegate(scenes.marble_flyaround, tmp_path)
    first, _ = delegate.sync(1.0)
    assert {m.prim_path for m in first.meshes} == {"/World/floor", "/World/marble"}
    snap, dirty = delegate.sync(7.0)
    assert dirty == {"/World/main_cam": dirty["/World/main_cam"]}
    eye = snap.cameras["/World/main_cam"].world_from_camera[:3, 3]
    assert np.allclose(eye, [14 * np.sin(np.pi / 2), 5.0, 14 * np.cos(np.pi / 2)])
    assert all(a is b for a, b in zip(snap.meshes, first.meshes))
    delegate.close()
