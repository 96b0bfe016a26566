"""open_stage: errors name the file; session layer, mask and payload loading."""

import pytest
from pxr import Sdf, Usd, UsdGeom

from delegate.errors import StageOpenError
from delegate.usd.stage import open_stage


def write_stage(path):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Sphere.Define(stage, "/World/a")
    UsdGeom.Sphere.Define(stage, "/World/b")
    stage.GetRootLayer().Save()
    return str(path)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(StageOpenError, match="nope.usda"):
        open_stage(str(tmp_path / "nope.usda"))
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\ndef Sphere \"x\" { this is not usd }\n")
    with pytest.raises(StageOpenError, match="bad.usda") as info:
        open_stage(str(bad))
    assert info.value.__cause__ is not None


def test_parse_error_and_directory_messages(tmp_path):
    """A parse error keeps USD's own commentary (file:line:column), not the C++ origin
    ("Error in 'pxrInternal_v0_…::Sdf_TextFileFormatParser::…' at line 48 in file …")."""
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\ndef Xform "a" {\n  float x = \n}\n')
    with pytest.raises(StageOpenError) as info:
        open_stage(str(bad))
    message = str(info.value)
    assert message.startswith(f"{bad}: cannot open stage: {bad}:3:")
    assert "pxrInternal" not in message and "Error in" not in message and "\n" not in message
    with pytest.raises(StageOpenError, match="is a directory, not a USD file"):
        open_stage(str(tmp_path))


def test_mask_and_session_layer(tmp_path):
    path = write_stage(tmp_path / "s.usda")
    stage = open_stage(path, mask=["/World/a"])
    assert stage.GetPrimAtPath("/World/a") and not stage.GetPrimAtPath("/World/b")
    session = Sdf.Layer.CreateNew(str(tmp_path / "session.usda"))
    over = Sdf.CreatePrimInLayer(session, "/World/b")
    over.specifier = Sdf.SpecifierOver
    over.active = False
    session.Save()
    stage = open_stage(path, session_layer=str(tmp_path / "session.usda"))
    assert not stage.GetPrimAtPath("/World/b").IsActive()
    with pytest.raises(StageOpenError, match="missing_session"):
        open_stage(path, session_layer=str(tmp_path / "missing_session.usda"))


def test_payloads_not_loaded(tmp_path):
    inner = write_stage(tmp_path / "inner.usda")
    stage = Usd.Stage.CreateNew(str(tmp_path / "outer.usda"))
    prim = stage.DefinePrim("/World")
    prim.GetPayloads().AddPayload(inner, "/World")
    stage.GetRootLayer().Save()
    assert open_stage(str(tmp_path / "outer.usda")).GetPrimAtPath("/World/a")
    unloaded = open_stage(str(tmp_path / "outer.usda"), load_payloads=False)
    assert not unloaded.GetPrimAtPath("/World/a")
