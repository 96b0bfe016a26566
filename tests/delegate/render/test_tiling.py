"""Tiles: camera sub-frusta that meet exactly at pixel boundaries and give the pixels of
one render target (float rounding of the vertex positions aside), and the band stream of
frames too big to hold whole."""

import numpy as np
import pytest

from delegate.frame import AOVS
from delegate.render.tiling import Tile, plan_tiles, tile_from_frame_ndc, tile_rows

from .snapshots import distant_light, lambert, perspective_camera, snapshot, sphere

ALL_AOVS = tuple(AOVS)


def test_tiles_cover_every_pixel_once():
    tiles = plan_tiles(1000, 333, 256)
    cover = np.zeros((333, 1000), int)
    for t in tiles:
        cover[t.y0:t.y1, t.x0:t.x1] += 1
    assert (cover == 1).all()
    assert max(t.width for t in tiles) <= 256 and max(t.height for t in tiles) <= 256
    assert [len(r) for r in tile_rows(tiles)] == [4, 4]


def test_tile_matrix_maps_the_tile_onto_its_own_ndc():
    t = Tile(30, 10, 50, 40)
    m = tile_from_frame_ndc(100, 80, t)
    def ndc(px, py, w, h):                      # pixel corner (from the top) → NDC
        return np.array([2 * px / w - 1, 1 - 2 * py / h, 0.0, 1.0])
    for (px, py), (tx, ty) in (((30, 10), (0, 0)), ((50, 40), (20, 30)), ((40, 25), (10, 15))):
        np.testing.assert_allclose(m @ ndc(px, py, 100, 80), ndc(tx, ty, 20, 30), atol=1e-12)


def scene():
    return snapshot([sphere("/World/a", radius=0.8, material="/Looks/lambert"),
                     sphere("/World/b", radius=0.6, centre=(0.7, 0.3, -0.8))],
                    [distant_light([0.3, 0.5, 1.0], 2.0)], [lambert(albedo=0.6)])


@pytest.mark.parametrize("samples", [1, 2])
def test_tiled_frame_equals_one_target(renderer_factory, samples):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    one = renderer_factory(width=72, height=60, pixel_samples=samples, shadow_map_size=256)
    tiled = renderer_factory(width=72, height=60, pixel_samples=samples, shadow_map_size=256,
                             tile_size=25)
    a = one.render(scene(), cam, aovs=ALL_AOVS)
    b = tiled.render(scene(), cam, aovs=ALL_AOVS)
    assert a.stats["tiles"] == 1 and b.stats["tiles"] == 9
    assert b.stats["passes"]["forward"] == 9
    # the same samples land in the same pixels: no coverage change anywhere (ids are
    # exact), values differ only by the rounding of the tile's vertex positions
    np.testing.assert_array_equal(a["primId"], b["primId"])
    for name in ALL_AOVS:
        diff = np.abs(a[name] - b[name]).max(axis=2)
        assert diff.max() <= 1e-4, (name, float(diff.max()))
        assert (diff == 0).mean() >= 0.6, name


def test_bands_stream_the_same_pixels(renderer_factory):
    cam = perspective_camera([0, 0, 5], [0, 0, 0], focal=4.0)
    r = renderer_factory(width=64, height=48, tile_size=20, shadow_map_size=256)
    whole = r.render(scene(), cam, aovs=("color", "depth"))
    banded = r.render_bands(scene(), cam, aovs=("color", "depth"))
    rows = []
    for band in banded:
        assert band.aovs["color"].shape == (band.y1 - band.y0, 64, 4)
        rows.append(band)
    assert [b.y0 for b in rows] == [0, 16, 32] and rows[-1].y1 == 48
    assert banded.stats["tiles"] == 12
    for name in ("color", "depth"):
        np.testing.assert_array_equal(np.concatenate([b.aovs[name] for b in rows]), whole[name])
