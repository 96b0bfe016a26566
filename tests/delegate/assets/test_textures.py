"""UsdUVTexture end to end: an emissive-textured quad filling an orthographic view.

With diffuse 0 and a zero specular colour (specular workflow) the pixel value is the
texture itself (no light scale), so each 16×16 block of the 64 px image must equal its
texel, sRGB-decoded, within 2/255; wrap modes and UsdTransform2d move texels as stated.
"""

import numpy as np
import pytest

from delegate.io.texture_image import srgb_to_linear
from delegate.settings import RenderSettings

from ..render.usd_scenes import render
from .textured_scenes import quad_stage, write_png

SIZE = 64
TEXELS = 4
BLOCK = SIZE // TEXELS
TOL = 2.0 / 255.0
SETTINGS = RenderSettings(width=SIZE, height=SIZE, pixel_samples=1, shadow_map_size=256)


@pytest.fixture
def checker(tmp_path):
    rng = np.random.default_rng(7)
    img = rng.integers(0, 256, (TEXELS, TEXELS, 3), dtype=np.uint8)
    # each logical texel is 2×2 identical file texels, so bilinear filtering at a block
    # centre reads exactly that texel
    doubled = np.repeat(np.repeat(img, 2, axis=0), 2, axis=1)
    return write_png(tmp_path / "tex.png", doubled), img


def block_centres(rgb, n=TEXELS):
    """The mean of the central 2×2 pixels of each block of an (n×n)-block image."""
    b = rgb.shape[0] // n
    c = b // 2
    return np.stack([[rgb[i * b + c - 1:i * b + c + 1, j * b + c - 1:j * b + c + 1].mean((0, 1))
                      for j in range(n)] for i in range(n)])


def colour(stage, ctx):
    return render(stage, SETTINGS, ctx=ctx).aovs["color"][..., :3]


def test_emissive_texture_equals_decoded_texels(ctx, checker):
    path, img = checker
    got = block_centres(colour(quad_stage(path), ctx))
    np.testing.assert_allclose(got, srgb_to_linear(img / 255.0), atol=TOL)


def test_indexed_st_primvar(ctx, checker):
    path, img = checker
    got = block_centres(colour(quad_stage(path, st_indexed=True), ctx))
    np.testing.assert_allclose(got, srgb_to_linear(img / 255.0), atol=TOL)


@pytest.mark.parametrize("mode", ["repeat", "clamp", "mirror", "black"])
def test_wrap_modes_over_uv_0_to_2(ctx, checker, mode):
    path, img = checker
    lin = srgb_to_linear(img / 255.0)        # rows: top of the file first (v = 1)
    got = block_centres(colour(quad_stage(path, uv_max=2.0, wrap=(mode, mode)), ctx), 8)
    # texel (i, j) of the 8×8 block grid sees uv = ((j+.5)/4, 2 - (i+.5)/4)
    want = np.zeros((8, 8, 3))
    for i in range(8):
        for j in range(8):
            u, v = (j + 0.5) / TEXELS, 2.0 - (i + 0.5) / TEXELS
            col, row = _wrap(u, mode), _wrap(v, mode)
            if col is None or row is None:
                continue
            want[i, j] = lin[TEXELS - 1 - int(row * TEXELS), int(col * TEXELS)]
    np.testing.assert_allclose(got, want, atol=TOL)


def _wrap(x, mode):
    if mode == "repeat":
        return x % 1.0
    if mode == "clamp":
        return min(x, 1.0 - 1e-6)
    if mode == "mirror":
        return 1.0 - abs(x % 2.0 - 1.0)
    return None if x > 1.0 else x


def test_transform2d_translation_moves_texels_by_one_column(ctx, checker):
    path, img = checker
    lin = srgb_to_linear(img / 255.0)
    got = block_centres(colour(quad_stage(path, transform=(0.25, 0.0)), ctx))
    np.testing.assert_allclose(got, np.roll(lin, -1, axis=1), atol=TOL)


@pytest.mark.parametrize("threshold", [0.5, 0.0])
def test_opacity_texture_masked_and_blended(ctx, tmp_path, threshold):
    img = np.full((TEXELS, TEXELS, 4), 255, np.uint8)
    img[:, TEXELS // 2:, 3] = 64                        # right half: alpha 64/255
    path = write_png(tmp_path / "mask.png", img)
    stage = quad_stage(path, slot="opacity", extra={"opacityThreshold": threshold},
                       wrap=("clamp", "clamp"))
    alpha = render(stage, SETTINGS, ctx=ctx).aovs["color"][..., 3]
    half_texel = BLOCK // 2                             # bilinear ramp around the edge
    left = alpha[:, : SIZE // 2 - half_texel]
    right = alpha[:, SIZE // 2 + half_texel:]
    np.testing.assert_allclose(left, 1.0, atol=TOL)
    # masked: 0.25 < 0.5 is discarded; blended: premultiplied alpha = 64/255 (raw alpha)
    np.testing.assert_allclose(right, 0.0 if threshold else 64 / 255, atol=TOL)


def test_missing_texture_uses_fallback_with_one_warning(ctx, tmp_path):
    from delegate.usd.scene_delegate import UsdSceneDelegate
    stage = quad_stage(tmp_path / "nope.png")
    delegate = UsdSceneDelegate(stage, SETTINGS)
    snapshot, _ = delegate.sync(0.0)
    delegate.close()
    assert len(snapshot.warnings) == 1 and "not found" in snapshot.warnings[0]
    assert "/World/Looks/tex" in snapshot.warnings[0]
    rgb = colour(stage, ctx)
    np.testing.assert_allclose(rgb[SIZE // 2, SIZE // 2], (1.0, 0.0, 1.0), atol=TOL)
