"""The thickness measure the translucency plan reads (geometry/measure.inward_chords)."""

import numpy as np
import trimesh

from delegate.geometry.measure import inward_chords, weld


def test_a_sphere_measures_its_diameter_and_radius():
    m = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    chords, normals, centres, widths, areas, seen = inward_chords(m.vertices, m.faces)
    assert len(chords) == len(m.faces)
    np.testing.assert_allclose(np.median(chords), 4.0, rtol=0.01)     # the diameter
    np.testing.assert_allclose(np.median(widths), 2.0, rtol=0.05)     # the radius
    np.testing.assert_allclose(areas.sum(), m.area, rtol=1e-9)
    np.testing.assert_allclose(np.einsum("ij,ij->i", normals, centres / 2.0), 1.0, atol=0.02)
    assert seen.max() == 0.0                                          # convex: sees nothing


def test_a_thin_sheet_measures_its_thickness_where_it_is_wide():
    """0.6 mm by 40 mm: its two big faces (the area) read 0.6; their width is the
    distance to the rim, the median a quarter of the side or so; the rims read the span."""
    m = trimesh.creation.box((40.0, 40.0, 0.6)).subdivide_to_size(4.0)
    chords, normals, _, widths, areas, _ = inward_chords(m.vertices, m.faces)
    big = np.abs(normals[:, 2]) > 0.9
    assert big.any() and (~big).any()
    np.testing.assert_allclose(np.average(chords[big], weights=areas[big]), 0.6, rtol=0.02)
    assert 3.0 < np.average(widths[big], weights=areas[big]) < 12.0
    np.testing.assert_allclose(np.median(chords[~big]), 40.0, rtol=0.05)


def test_face_varying_soups_are_welded_before_measuring():
    m = trimesh.creation.icosphere(subdivisions=2)
    soup = m.vertices[m.faces.reshape(-1)]
    tris = np.arange(len(soup)).reshape(-1, 3)
    p, t = weld(soup, tris)
    assert len(p) == len(m.vertices) and t.shape == m.faces.shape
    chords = inward_chords(soup, tris)[0]
    np.testing.assert_allclose(np.median(chords), 2.0, rtol=0.02)    # closed again


def test_a_torus_sees_itself_across_its_hole():
    """The inner ring's outward hemisphere looks across the hole at the ring; the outer
    equator sees nothing."""
    m = trimesh.creation.torus(1.0, 0.3, major_sections=64, minor_sections=32)
    _, _normals, centres, _, areas, seen = inward_chords(m.vertices, m.faces)
    r = np.linalg.norm(centres[:, :2], axis=1)
    inner, outer = r < 0.8, r > 1.2
    assert np.average(seen[inner], weights=areas[inner]) > 0.2
    assert np.average(seen[outer], weights=areas[outer]) < 0.05
