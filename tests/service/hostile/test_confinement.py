"""Reads and writes confined to the roots: every layer and asset a stage resolves (4), a
folder swapped for a symlink after submit (5): failures of issue 13, reproduced and held.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]


# === 4. reads outside the input roots =================================================
def _scene_depending_on(folder: Path, target: Path, kind: str, shot: Path) -> Path:
    """A copy of the shot that also depends on ``target``'s layer or asset by ``kind``."""
    from pxr import Sdf
    extra = target / "extra.usda"
    if not extra.exists():
        layer = Sdf.Layer.CreateNew(str(extra))
        prim = Sdf.CreatePrimInLayer(layer, "/Extra")
        prim.specifier, prim.typeName = Sdf.SpecifierDef, "Sphere"
        layer.Save()
        (target / "tex.png").write_bytes(b"\x89PNG not read")
    path = folder / f"{kind}-{target.name}.usda"
    layer = Sdf.Layer.CreateNew(str(path))
    layer.subLayerPaths.append(str(shot))
    rel = os.path.relpath(extra, folder)
    if kind == "sublayer":
        layer.subLayerPaths.append(rel)
    prim = Sdf.CreatePrimInLayer(layer, "/World/dep")
    prim.specifier = Sdf.SpecifierOver if kind in ("texture", "clip") else Sdf.SpecifierDef
    if kind == "reference":
        prim.referenceList.Prepend(Sdf.Reference(rel, "/Extra"))
    elif kind == "payload":
        prim.payloadList.Prepend(Sdf.Payload(rel, "/Extra"))
    elif kind == "texture":
        prim.typeName = "Shader"
        Sdf.AttributeSpec(prim, "inputs:file", Sdf.ValueTypeNames.Asset).default = \
            Sdf.AssetPath(os.path.relpath(target / "tex.png", folder))
    elif kind == "clip":
        prim.SetInfo("clips", {"default": {"assetPaths": Sdf.AssetPathArray([Sdf.AssetPath(rel)]),
                                           "primPath": "/Extra"}})
    layer.Save()
    return path


@pytest.mark.parametrize("kind", ["sublayer", "reference", "payload", "texture", "clip"])
def test_4_every_layer_and_asset_a_stage_resolves_is_confined(farm, kind):
    outside = _scene_depending_on(farm.inside, farm.outside, kind, farm.shot)
    job = farm.job(farm.submit(outside, f"read-{kind}/f.####.exr"))
    assert job["state"] == "failed"
    named = "tex.png" if kind == "texture" else "extra.usda"
    assert f"{farm.outside / named}" in job["error"] and "outside the allowed roots" in job["error"]
    assert not (farm.renders / f"read-{kind}").exists() or \
        not list((farm.renders / f"read-{kind}").iterdir())
    assert farm.events(job["id"], "retry") == []           # a user error: no retry
    # The same scene depending on a file inside the roots renders.
    inside_dir = farm.inside / "deps"
    inside_dir.mkdir(exist_ok=True)
    ok = _scene_depending_on(farm.inside, inside_dir, kind, farm.shot)
    assert farm.job(farm.submit(ok, f"read-{kind}-ok/f.####.exr"))["state"] == "done"


# === 5. writes outside the root after submit ==========================================
def test_5_a_folder_swapped_for_a_symlink_after_submit_is_never_followed(stepped):
    (stepped.renders / "swap").mkdir()
    (stepped.renders / "deep/a/b").mkdir(parents=True)
    last = stepped.submit(stepped.shot, "swap/f.####.exr", "1:2")
    deep = stepped.submit(stepped.shot, "deep/a/b/f.####.exr", "1:2")
    # Accepted (real folders inside the root); then swapped for links to the outside.
    os.rename(stepped.renders / "swap", stepped.renders / "swap-was")
    os.symlink(stepped.outside, stepped.renders / "swap")
    os.rename(stepped.renders / "deep/a", stepped.renders / "deep/a-was")
    (stepped.outside / "b").mkdir()
    os.symlink(stepped.outside, stepped.renders / "deep/a")
    while stepped.step():
        pass
    for job_id, link in ((last, "'swap'"), (deep, "'a'")):
        job = stepped.job(job_id)
        assert job["state"] == "failed", job
        assert f"{link} is a symbolic link" in job["error"]
    assert [p for p in stepped.outside.rglob("*") if p.is_file()] == []
