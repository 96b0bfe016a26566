"""``hdjade bench gallery --out DIR``: render every USD asset under ../shared/assets to a
PNG preview plus one contact sheet, so anyone can look at what the delegate shows; assets
whose looks hide in variants (the shader ball's MaterialX materials) get a tile per
variant (``GALLERY_VARIANTS``).

Each asset opens with payloads loaded, strict off, its own lights (else the camera
light) and its ``main_cam`` or a framing camera. ``render_asset`` is also what the asset
tests call; it returns the frame with the warnings logged while reading and drawing.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import HdJadeError
from ..settings import RenderSettings

log = logging.getLogger(__name__)

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
SHEET_COLUMNS = 8
WARNING_LOGGERS = ("hdjade", "delegate")
SHADER_BALL = "usd-wg-assets/full_assets/StandardShaderBall/standard_shader_ball_scene.usda"
# Extra tiles: an asset rendered again with variant selections (prim, variant set, name) —
# the shader ball's MaterialX looks live in .mtlx files its variants reference.
GALLERY_VARIANTS = {SHADER_BALL: tuple(
    (("/standard_shader_ball_scene", "example_material", f"mtlx_{look}"),
     ("/standard_shader_ball_scene/materials/examples", "material_model", model))
    for model in ("standard_surface", "OpenPBRSurface")
    for look in ("bubblegum", "gold", "glass", "plastic"))}
VARIANT_CAMERAS = {SHADER_BALL: "/standard_shader_ball_scene/camera"}   # the asset's own


def default_assets_root() -> Path:
    return Path(__file__).resolve().parents[2].parent / "shared" / "assets"


@dataclass
class AssetResult:
    asset: str
    coverage: float = 0.0
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    preview: str | None = None


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        if record.name.startswith(WARNING_LOGGERS):
            self.messages.append(record.getMessage())


def render_asset(path: str | Path, size: int = 96, ctx=None, variants=(), camera=None,
                 **overrides):
    """(Frame or None, AssetResult) for one USD file, with ``variants`` ((prim path,
    variant set, selection), …) selected in its session layer; never raises for asset
    problems."""
    from ..api import StageRenderer
    settings = RenderSettings(width=size, height=size, pixel_samples=1, shadow_map_size=256,
                              cube_face_size=16, strict=False).replace(**overrides)
    collect = _Collect()
    logging.getLogger().addHandler(collect)
    result, frame = AssetResult(str(path)), None
    t0 = time.perf_counter()
    try:
        with StageRenderer(_stage_with(path, variants), camera, settings=settings, ctx=ctx,
                           stage_path=str(path)) as r:
            frame = r.render(None)
        result.coverage = float((frame.aovs["color"][..., 3] > 0.5).mean())
    except HdJadeError as e:
        result.error = str(e)
    except Exception as e:      # a reader bug must not stop the gallery: recorded, logged
        log.exception("%s: render failed", path)
        result.error = f"{type(e).__name__}: {e}"
    finally:
        logging.getLogger().removeHandler(collect)
    result.seconds = round(time.perf_counter() - t0, 3)
    result.warnings = sorted(set(collect.messages))
    return frame, result


def _stage_with(path, variants):
    """The path itself, or the opened stage with the variant selections authored in its
    session layer (the asset's files are never written)."""
    if not variants:
        return str(path)
    from pxr import Usd

    from ..usd.stage import open_stage
    stage = open_stage(str(path))
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for prim_path, variant_set, selection in variants:
            prim = stage.GetPrimAtPath(prim_path)
            if prim:
                prim.GetVariantSets().GetVariantSet(variant_set).SetVariantSelection(selection)
    return stage


def gallery_entries(root: Path) -> list[tuple[str, Path, tuple, str | None]]:
    """(label, file, variant selections, camera) for every asset, plus GALLERY_VARIANTS
    tiles (seen through VARIANT_CAMERAS)."""
    out = []
    for path in find_assets(root):
        rel = str(path.relative_to(root))
        out.append((rel, path, (), None))
        for variants in GALLERY_VARIANTS.get(rel, ()):
            label = rel + "{" + ",".join(f"{v[1]}={v[2]}" for v in variants) + "}"
            out.append((label, path, variants, VARIANT_CAMERAS.get(rel)))
    return out


def find_assets(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.suffix in USD_SUFFIXES and p.is_file())


def run_gallery(out_dir, size: int = 256, root: Path | None = None) -> dict:
    """Render every asset under ``root`` to ``out_dir``; returns {asset: result dict} and
    writes ``gallery.json`` and ``contact_sheet.png``."""
    from ..gl.context import create_context
    from ..io.preview import write_preview
    root = Path(root or default_assets_root())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = create_context()
    results, tiles = {}, []
    try:
        for rel, path, variants, camera in gallery_entries(root):
            frame, res = render_asset(path, size, ctx=ctx, variants=variants, camera=camera)
            res.asset = rel
            if frame is not None:
                png = out / (rel.replace("/", "__").replace("{", "__").replace("}", "")
                             .replace(",", "__") + ".png")
                write_preview(png, frame.aovs["color"][..., :3])
                res.preview = str(png)
                tiles.append((rel, frame.aovs["color"][..., :3]))
            log.info("%s: coverage %.3f, %d warnings, %s", rel, res.coverage, len(res.warnings),
                     res.error or "ok")
            results[rel] = res.__dict__
    finally:
        ctx.release()
    if tiles:
        write_contact_sheet(out / "contact_sheet.png", tiles, size)
    (out / "gallery.json").write_text(json.dumps(results, indent=1))
    return results


def write_contact_sheet(path: Path, tiles, size: int):
    """Tiles in a grid (``SHEET_COLUMNS`` wide), labels drawn when OIIO has a font."""
    import OpenImageIO as oiio

    from ..io.preview import to_display
    cols = min(SHEET_COLUMNS, len(tiles))
    rows = math.ceil(len(tiles) / cols)
    sheet = np.zeros((rows * size, cols * size, 3), np.float32)
    for i, (_, rgb) in enumerate(tiles):
        r, c = divmod(i, cols)
        img = to_display(rgb)
        h, w = img.shape[:2]
        sheet[r * size:r * size + min(h, size), c * size:c * size + min(w, size)] = \
            img[:size, :size]
    buf = oiio.ImageBuf(oiio.ImageSpec(sheet.shape[1], sheet.shape[0], 3, "float"))
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(sheet))
    for i, (name, _) in enumerate(tiles):
        r, c = divmod(i, cols)
        label = Path(name).stem[:28]
        oiio.ImageBufAlgo.render_text(buf, c * size + 3, r * size + 12, label, 11,
                                      textcolor=(1.0, 1.0, 0.2))
    if not buf.write(str(path), "uint8"):
        raise OSError(f"{path}: {buf.geterror()}")


def _gallery_args(p):
    p.add_argument("--out", required=True, type=Path, help="output folder (PNGs, sheet, json)")
    p.add_argument("--size", type=int, default=256, help="preview size in pixels")
    p.add_argument("--root", type=Path, default=None, help="assets folder (../shared/assets)")


def _gallery_run(args) -> str:
    results = run_gallery(args.out, args.size, args.root)
    failed = [k for k, v in results.items() if v["error"]]
    return (f"gallery: {len(results)} assets, {len(failed)} failed, sheet "
            f"{args.out / 'contact_sheet.png'}")


# (name, help, add_arguments, run): registered by the bench CLI (delegate/cli/bench.py)
BENCH = ("gallery", "render every asset under ../shared/assets to PNGs + contact sheet",
         _gallery_args, _gallery_run)
