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


# === MaterialX documents and expression variables: checked before they are opened ====
LOOK_USDA = """#usda 1.0
(
    subLayers = [@{shot}@]
)
def Scope "Looks" (
    prepend references = @{doc}@</MaterialX/Materials>
)
{{
}}
over "World"
{{
    over "ball"
    {{
        rel material:binding = </Looks/look>
    }}
}}
"""
IMAGE_LOOK = """<?xml version="1.0"?>
<materialx version="1.39"{prefix}>
  {include}
  <image name="img" type="color3"><input name="file" type="filename" value="{file}" /></image>
  <standard_surface name="srf" type="surfaceshader">
    <input name="base_color" type="color3" nodename="img" />
  </standard_surface>
  <surfacematerial name="look" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="srf" />
  </surfacematerial>
</materialx>
"""
INCLUDED_LOOK = """<?xml version="1.0"?>
<materialx version="1.39">
  <standard_surface name="srf" type="surfaceshader">
    <input name="base_color" type="color3" value="1, 0, 0" />
  </standard_surface>
  <surfacematerial name="look" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="srf" />
  </surfacematerial>
</materialx>
"""
MTLX_KINDS = ["image", "fileprefix", "udim", "include"]


def write_png(path: Path, rgb=(1.0, 0.0, 0.0)) -> Path:
    import numpy as np
    import OpenImageIO as oiio
    pixels = np.tile(np.array(rgb, np.float32), (4, 4, 1))
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(4, 4, 3, oiio.UINT8))
    out.write_image(pixels)
    out.close()
    return path


def mtlx_scene(folder: Path, target: Path, kind: str, shot: Path) -> Path:
    """A copy of the shot whose ball is bound to a .mtlx look (in ``folder``) that reads
    ``target``'s files by ``kind``: an image file, a file prefix, UDIM tiles, an include."""
    target.mkdir(exist_ok=True)
    rel = os.path.relpath(target, folder)
    for name in ("tex.png", "tex.1001.png", "tex.1002.png"):
        write_png(target / name)
    (target / "lib.mtlx").write_text(INCLUDED_LOOK)
    fields = {"prefix": "", "include": "", "file": f"{rel}/tex.png"}
    if kind == "fileprefix":
        fields.update(prefix=f' fileprefix="{rel}/"', file="tex.png")
    elif kind == "udim":
        fields["file"] = f"{rel}/tex.<UDIM>.png"
    doc = folder / f"{kind}-{target.name}.mtlx"
    if kind == "include":
        doc.write_text(f'<?xml version="1.0"?>\n<materialx version="1.39">\n  <xi:include '
                       f'href="{rel}/lib.mtlx" />\n</materialx>\n')
    else:
        doc.write_text(IMAGE_LOOK.format(**fields))
    usd = folder / f"{kind}-{target.name}.usda"
    usd.write_text(LOOK_USDA.format(shot=shot, doc=doc.name))
    return usd


@pytest.mark.parametrize("kind", MTLX_KINDS)
def test_materialx_files_outside_the_roots_are_refused_before_they_are_read(farm, kind):
    """Before: the look's texture (or included material) outside the roots was rendered."""
    scene = mtlx_scene(farm.inside, farm.outside / kind, kind, farm.shot)
    job = farm.job(farm.submit(scene, f"mtlx-{kind}/f.####.exr", "1"))
    assert job["state"] == "failed", job
    offending = farm.outside / kind / ("lib.mtlx" if kind == "include" else
                                       "tex.1001.png" if kind == "udim" else "tex.png")
    assert f"{offending}' (named by {farm.inside / scene.stem}.mtlx" in job["error"], job["error"]
    assert "outside the allowed roots" in job["error"]
    assert farm.events(job["id"], "retry") == []
    # The same look reading files inside the roots renders them.
    ok = mtlx_scene(farm.inside, farm.inside / f"deps-{kind}", kind, farm.shot)
    assert farm.job(farm.submit(ok, f"mtlx-{kind}-ok/f.####.exr", "1"))["state"] == "done"


def test_an_include_outside_is_refused_without_being_opened(farm):
    """The include outside is a FIFO: had anything opened it, the render would block."""
    (farm.outside / "pipe.mtlx").unlink(missing_ok=True)
    os.mkfifo(farm.outside / "pipe.mtlx")
    doc = farm.inside / "via-pipe.mtlx"
    doc.write_text(f'<?xml version="1.0"?>\n<materialx version="1.39">\n  <xi:include '
                   f'href="{farm.outside}/pipe.mtlx" />\n</materialx>\n')
    scene = farm.inside / "via-pipe.usda"
    scene.write_text(LOOK_USDA.format(shot=farm.shot, doc=doc.name))
    job = farm.job(farm.submit(scene, "mtlx-pipe/f.####.exr", "1"))
    assert job["state"] == "failed"
    assert f"input MaterialX include '{farm.outside}/pipe.mtlx' (named by {doc})" in job["error"]


EXPRESSION_USDA = """#usda 1.0
(
    expressionVariables = {{
        string DIR = "{dir}"
    }}
    subLayers = [@`"${{DIR}}/extra.usda"`@, @{shot}@]
)
"""


def test_an_expression_variable_layer_outside_is_refused_before_usd_opens_it(farm):
    """Before: USD read the outside layer, then the check refused it. The outside layer is
    a FIFO here: opening it would block."""
    fifo = farm.outside / "exprdir"
    fifo.mkdir(exist_ok=True)
    os.mkfifo(fifo / "extra.usda")
    scene = farm.inside / "expression.usda"
    scene.write_text(EXPRESSION_USDA.format(dir=os.path.relpath(fifo, farm.inside),
                                            shot=farm.shot))
    job = farm.job(farm.submit(scene, "expr/f.####.exr", "1"))
    assert job["state"] == "failed"
    assert f"input layer '{fifo / 'extra.usda'}' (named by {scene})" in job["error"]
    assert "outside the allowed roots" in job["error"]
    inside = farm.inside / "exprdir"
    inside.mkdir(exist_ok=True)
    (inside / "extra.usda").write_text('#usda 1.0\ndef Sphere "Extra" {}\n')
    scene.write_text(EXPRESSION_USDA.format(dir="exprdir", shot=farm.shot))
    assert farm.job(farm.submit(scene, "expr-ok/f.####.exr", "1"))["state"] == "done"
