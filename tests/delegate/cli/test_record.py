"""``hdjade record``: usdrecord's frames, placeholders and error behaviour."""

import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from delegate import scenes
from delegate.cli.main import main
from delegate.errors import OutputError
from delegate.io.exr import read_exr
from delegate.record import output_path, parse_frames


def test_frame_range_writes_one_file_per_frame(tmp_path, animated_usd, capsys):
    out = tmp_path / "out.####.exr"
    rc = main(["record", str(animated_usd), str(out), "--frames", "1:3", "-w", "32",
               "--set", "pixelSamples=1", "--stats", str(tmp_path / "stats.json")])
    assert rc == 0
    files = sorted(p.name for p in tmp_path.glob("out.*.exr"))
    assert files == ["out.0001.exr", "out.0002.exr", "out.0003.exr"]
    # the ball moves right by one unit per frame: its alpha centroid moves right
    xs = []
    for name in files:
        ch, header = read_exr(tmp_path / name)
        assert ch["R"].shape == (16, 32)  # height from the camera aperture aspect
        a = ch["A"]
        xs.append((a * np.arange(32)).sum() / a.sum())
        assert header["timeCode"] == float(name.split(".")[1])
    assert xs[0] < xs[1] < xs[2]
    import json
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert [f["time"] for f in stats["frames"]] == [1.0, 2.0, 3.0]
    assert all(f["passes"]["forward"] == 1 for f in stats["frames"])


@pytest.mark.parametrize("pattern,time,expected", [
    ("a.####.exr", 7, "a.0007.exr"), ("a.#.exr", 12, "a.12.exr"),
    ("a.###.##.exr", 1.5, "a.001.50.exr"), ("shot_##.exr", 3, "shot_03.exr")])
def test_placeholder_rules(pattern, time, expected):
    assert output_path(pattern, time, has_frames=True) == expected


@pytest.mark.parametrize("pattern", ["a.exr", "a.##.#_##.exr"])
def test_frames_need_exactly_one_placeholder(pattern):
    with pytest.raises(OutputError, match="exactly one frame placeholder"):
        output_path(pattern, 1, has_frames=True)


def test_frame_specs():
    assert parse_frames("1:3") == [1.0, 2.0, 3.0]
    assert parse_frames("1:10x3") == [1.0, 4.0, 7.0, 10.0]
    assert parse_frames("3:1") == [3.0, 2.0, 1.0]
    assert parse_frames("1,5,9:10") == [1.0, 5.0, 9.0, 10.0]


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "delegate", *args], check=False,
                          capture_output=True, text=True)


def test_missing_file_is_one_line_and_exit_1(tmp_path):
    r = run_cli("record", str(tmp_path / "missing.usda"), str(tmp_path / "o.exr"))
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing.usda" in lines[0]
    assert not list(tmp_path.glob("*.exr"))


def test_bad_frame_spec_and_missing_placeholder_exit_1(tmp_path, animated_usd):
    r = run_cli("record", str(animated_usd), str(tmp_path / "o.####.exr"), "--frames", "1:x")
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "1:x" in r.stderr
    r = run_cli("record", str(animated_usd), str(tmp_path / "o.exr"), "--frames", "1:2")
    assert r.returncode == 1 and "placeholder" in r.stderr
    r = run_cli("record", str(animated_usd), str(tmp_path / "o.exr"), "--camera", "/World/nope")
    assert r.returncode == 1 and "/World/nope" in r.stderr
    r = run_cli("record", str(animated_usd), str(tmp_path / "o.exr"), "--set", "cubeFaceSize=1")
    assert r.returncode == 1 and "cubeFaceSize" in r.stderr
    assert not list(tmp_path.glob("o*.exr"))


def test_bad_prim_is_skipped_by_default_and_fatal_in_strict_mode(tmp_path):
    path = tmp_path / "bad.usda"
    stage = Usd.Stage.CreateNew(str(path))
    good = UsdGeom.Sphere.Define(stage, "/World/good")
    good.CreateRadiusAttr(1.0)
    bad = UsdGeom.Mesh.Define(stage, "/World/bad")
    bad.CreatePointsAttr([(0, 0, 0), (float("nan"), 0, 0), (0, 1, 0)])
    bad.CreateFaceVertexCountsAttr([3])
    bad.CreateFaceVertexIndicesAttr([0, 1, 2])
    scenes.distant_light(stage, "/World/sun", [0, 0, 1], 2.0)
    scenes.camera(stage, [0, 0, 8], [0, 0, 0], aperture_mm=(20.0, 20.0))
    stage.GetRootLayer().Save()
    ok = run_cli("record", str(path), str(tmp_path / "ok.exr"), "-w", "24")
    assert ok.returncode == 0
    assert "/World/bad" in ok.stderr and ok.stderr.count("/World/bad") == 1
    ch, _ = read_exr(tmp_path / "ok.exr")
    assert ch["A"].mean() > 0.05  # the good sphere rendered
    strict = run_cli("record", str(path), str(tmp_path / "strict.exr"), "-w", "24", "--set", "strict=1")
    assert strict.returncode == 1
    assert "</World/bad>.points" in strict.stderr and len(strict.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "strict.exr").exists()


def test_render_settings_prim_sets_resolution_and_camera(tmp_path, animated_usd):
    from pxr import Sdf, UsdRender
    stage = Usd.Stage.Open(str(animated_usd))
    scenes.camera(stage, [0, 0, -12], [0, 0, 0], aperture_mm=(30.0, 15.0), path="/World/back_cam")
    rs = UsdRender.Settings.Define(stage, "/Render/settings")
    rs.CreateResolutionAttr(Gf.Vec2i(40, 20))
    rs.CreateCameraRel().SetTargets([Sdf.Path("/World/back_cam")])
    stage.GetRootLayer().Save()
    rc = main(["record", str(animated_usd), str(tmp_path / "rs.exr"), "-rs", "/Render/settings",
               "--set", "pixelSamples=1"])
    assert rc == 0
    ch, header = read_exr(tmp_path / "rs.exr")
    assert ch["R"].shape == (20, 40)
    assert header["hdjade:camera"] == "/World/back_cam"


def test_purposes_flag_selects_what_is_drawn(tmp_path):
    path = tmp_path / "purpose.usda"
    stage = Usd.Stage.CreateNew(str(path))
    for name, purpose, x in (("plain", "default", -2.5), ("proxy", "proxy", 0.0), ("render", "render", 2.5)):
        s = UsdGeom.Sphere.Define(stage, f"/World/{name}")
        s.CreatePurposeAttr(purpose)
        s.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
    scenes.camera(stage, [0, 0, 12], [0, 0, 0], aperture_mm=(30.0, 10.0))
    stage.GetRootLayer().Save()
    def coverage(*flags):
        out = tmp_path / f"p{len(flags)}{flags[-1] if flags else ''}.exr"
        assert main(["record", str(path), str(out), "-w", "60", "--set", "pixelSamples=1", *flags]) == 0
        a = read_exr(out)[0]["A"]
        # sphere centres land on columns 9, 30 and 51 (8.3 px per unit)
        return [a[:, 6:12].sum() > 0, a[:, 27:33].sum() > 0, a[:, 48:54].sum() > 0]
    assert coverage() == [True, True, False]                       # usdrecord: default + proxy
    assert coverage("--purposes", "render") == [True, False, True]


def test_frames_in_one_process_equal_one_process_per_frame(tmp_path, animated_usd):
    one = tmp_path / "one.#.exr"
    assert run_cli("record", str(animated_usd), str(one), "--frames", "1:3", "-w", "24",
                   "--set", "exrType=float", "--aovs", "color,depth").returncode == 0
    for f in (1, 2, 3):
        r = run_cli("record", str(animated_usd), str(tmp_path / "sep.#.exr"), "--frames", str(f),
                    "-w", "24", "--set", "exrType=float", "--aovs", "color,depth")
        assert r.returncode == 0
        a, _ = read_exr(tmp_path / f"one.{f}.exr")
        b, _ = read_exr(tmp_path / f"sep.{f}.exr")
        for name in a:
            np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-6)


# --- usdrecord parity -------------------------------------------------------------------
def test_png_output_is_the_display_image_and_no_extension_is_an_error(tmp_path, animated_usd,
                                                                       capsys):
    import OpenImageIO as oiio
    assert main(["record", str(animated_usd), str(tmp_path / "f.png"), "-w", "32",
                 "--set", "pixelSamples=1"]) == 0
    assert oiio.ImageInput.open(str(tmp_path / "f.png")).format_name() == "png"
    assert main(["record", str(animated_usd), str(tmp_path / "f"), "-w", "32"]) == 1
    assert "no file extension" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.usda", "f.png"]


def test_output_problems_are_reported_before_rendering(tmp_path, animated_usd, capsys,
                                                       monkeypatch):
    import delegate.api
    rendered = []
    monkeypatch.setattr(delegate.api.StageRenderer, "render",
                        lambda self, *a, **k: rendered.append(a))
    for out, message in ((tmp_path / "nope" / "f.exr", "does not exist"),
                         (tmp_path / "f.bmp", "unknown extension"),
                         (tmp_path / "f.png", "color AOV only")):
        rc = main(["record", str(animated_usd), str(out), "-w", "32", "--aovs", "color,depth"])
        assert rc == 1 and message in capsys.readouterr().err
    assert rendered == []


def test_empty_image_warns_and_fails_under_strict(tmp_path, animated_usd, capsys, caplog):
    args = ["record", str(animated_usd), str(tmp_path / "f.exr"), "-w", "32", "--mask", "/Nope"]
    with caplog.at_level("WARNING"):
        assert main(args) == 0
    assert [r.getMessage() for r in caplog.records] == [
        (f"{animated_usd}: empty image at earliest time: nothing drawn (no visible geometry "
         "for the purposes and mask, or none in view of camera /__hdjade_framing_camera)")]
    assert (tmp_path / "f.exr").exists()
    (tmp_path / "f.exr").unlink()
    assert main(args + ["--strict"]) == 1
    assert "empty image" in capsys.readouterr().err and not (tmp_path / "f.exr").exists()


def test_only_over_and_class_prims_is_an_empty_image(tmp_path, capsys):
    path = tmp_path / "overs.usda"
    path.write_text('#usda 1.0\nover "a" {\n  def Sphere "s" {}\n}\nclass "c" {\n'
                    '  def Sphere "s" {}\n}\n')
    assert main(["record", str(path), str(tmp_path / "f.exr"), "-w", "16", "--strict"]) == 1
    assert "nothing drawn" in capsys.readouterr().err


def test_purposes_are_validated(tmp_path, animated_usd, capsys):
    assert main(["record", str(animated_usd), str(tmp_path / "f.exr"), "--purposes", "bogus"]) == 1
    assert "unknown purpose 'bogus'" in capsys.readouterr().err


def test_non_terminal_stderr_gets_a_line_per_frame_and_a_summary(tmp_path, animated_usd,
                                                                  capsys):
    assert main(["record", str(animated_usd), str(tmp_path / "f.#.png"), "-f", "1:3", "-w",
                 "32", "--set", "pixelSamples=1"]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    assert [line.split(" → ")[0] for line in lines[:3]] == [
        f"hdjade: frame {i}/3 (time {i})" for i in (1, 2, 3)]
    assert lines[3].startswith("hdjade: wrote 3 frames in ") and len(lines) == 4


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    from delegate import __version__
    assert capsys.readouterr().out.strip() == f"hdjade {__version__}"


def test_directory_input_and_unknown_camera_messages(tmp_path, animated_usd, capsys):
    assert main(["record", str(tmp_path), str(tmp_path / "f.exr")]) == 1
    assert "is a directory, not a USD file" in capsys.readouterr().err
    assert main(["record", str(animated_usd), str(tmp_path / "f.exr"), "--camera", "x"]) == 1
    assert "cameras on the stage: /World/main_cam" in capsys.readouterr().err


def test_aovs_without_colour_record_and_an_empty_frame_is_still_reported(tmp_path):
    """``--aovs translucency`` (no colour AOV) writes the translucency layer; with primId
    among the AOVs an empty frame is still caught (strict: exit 1, nothing written)."""
    import OpenEXR
    out = tmp_path / "t.exr"
    r = run_cli("record", "scenes/demo.usda", str(out), "-w", "32", "--aovs", "translucency")
    assert r.returncode == 0, r.stderr
    with OpenEXR.File(str(out)) as f:
        channels = set(f.channels())
    assert any(c.startswith("translucency") for c in channels) and "R" not in channels
    empty = run_cli("record", "scenes/demo.usda", str(tmp_path / "e.exr"), "-w", "32",
                    "--aovs", "primId", "--mask", "/Nope", "--set", "strict=1")
    assert empty.returncode == 1 and "empty image" in empty.stderr
    assert not (tmp_path / "e.exr").exists()
