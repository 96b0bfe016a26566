"""UsdGeom.Mesh reading: winding, normals and primvars on the right drawn vertices."""

import numpy as np
from pxr import Gf, Sdf, UsdGeom, Vt

from .usd_helpers import (
    define_mesh,
    mesh_of,
    quad,
    set_primvar,
    snapshot,
    triangle_normals,
    two_quads,
)

Float3 = Sdf.ValueTypeNames.Color3fArray


def test_concave_polygon_area_and_winding(stage):
    star = []
    for i in range(10):
        r, a = (1.0 if i % 2 == 0 else 0.4), np.pi * 2 * i / 10
        star.append([r * np.cos(a), 0.0, -r * np.sin(a)])       # in XZ, CCW about +Y
    define_mesh(stage, "/star", star, [10], range(10))
    mesh = mesh_of(snapshot(stage, strict=True), "/star")
    x, z = np.array(star)[:, 0], -np.array(star)[:, 2]
    shoelace = 0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)
    n = triangle_normals(mesh)
    assert len(mesh.indices) == 8 and (n[:, 1] > 0).all()
    assert abs(0.5 * n[:, 1].sum() - shoelace) < 1e-6          # float32 points
    assert (mesh.face_ids == 0).all()


def test_left_handed_flips_winding(stage):
    quad(stage, "/rh")
    quad(stage, "/lh", orientation=UsdGeom.Tokens.leftHanded)
    snap = snapshot(stage, strict=True)
    assert (triangle_normals(mesh_of(snap, "/rh"))[:, 2] > 0).all()
    lh = mesh_of(snap, "/lh")
    assert (triangle_normals(lh)[:, 2] < 0).all()              # CW in authored order = front -Z
    assert np.allclose(lh.normals, [0, 0, -1])                 # flat computed normal follows


def test_face_varying_normals_land_on_corners(stage):
    mesh = two_quads(stage)
    normals = [[0, 0, 1]] * 4 + [[0, 1, 0]] * 4
    mesh.CreateNormalsAttr(normals)
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    m = mesh_of(snapshot(stage, strict=True), "/pair")
    assert len(m.points) == 8                                  # one drawn vertex per corner
    by_face = {f: m.normals[m.indices[m.face_ids == f]].reshape(-1, 3) for f in (0, 1)}
    assert np.allclose(by_face[0], [0, 0, 1]) and np.allclose(by_face[1], [0, 1, 0])


def test_uniform_indexed_primvar_normals(stage):
    mesh = two_quads(stage)
    set_primvar(mesh.GetPrim(), "normals", Sdf.ValueTypeNames.Normal3fArray,
                Vt.Vec3fArray([(1, 0, 0), (0, 0, 1)]), UsdGeom.Tokens.uniform, indices=[1, 0])
    mesh.CreateNormalsAttr([(0, 1, 0)] * 6)       # primvars:normals wins over normals
    m = mesh_of(snapshot(stage, strict=True), "/pair")
    assert np.allclose(m.normals[m.indices[m.face_ids == 0]].reshape(-1, 3), [0, 0, 1])
    assert np.allclose(m.normals[m.indices[m.face_ids == 1]].reshape(-1, 3), [1, 0, 0])


def test_vertex_display_color_keeps_shared_vertices(stage):
    mesh = two_quads(stage)
    colors = [(i / 5, 0, 1 - i / 5) for i in range(6)]
    set_primvar(mesh.GetPrim(), "displayColor", Float3, colors, UsdGeom.Tokens.vertex)
    m = mesh_of(snapshot(stage, strict=True), "/pair")
    assert len(m.points) == 6                                  # vertex mode: points as drawn
    pts = np.asarray(mesh.GetPointsAttr().Get())
    for i, c in enumerate(colors):
        j = int(np.flatnonzero(np.all(m.points == pts[i], axis=1))[0])
        assert np.allclose(m.colors[j], c)


def test_face_varying_indexed_display_color_and_uniform_opacity(stage):
    mesh = two_quads(stage)
    red, green = (1, 0, 0), (0, 1, 0)
    set_primvar(mesh.GetPrim(), "displayColor", Float3, [red, green],
                UsdGeom.Tokens.faceVarying, indices=[0, 0, 0, 0, 1, 1, 1, 1])
    set_primvar(mesh.GetPrim(), "displayOpacity", Sdf.ValueTypeNames.FloatArray, [0.25, 0.75],
                UsdGeom.Tokens.uniform)
    m = mesh_of(snapshot(stage, strict=True), "/pair")
    for face, color, alpha in ((0, red, 0.25), (1, green, 0.75)):
        corners = m.indices[m.face_ids == face].ravel()
        assert np.allclose(m.colors[corners], color) and np.allclose(m.opacity[corners], alpha)


def test_constant_color_and_st(stage):
    mesh = quad(stage)
    set_primvar(mesh.GetPrim(), "displayColor", Float3, [(0.1, 0.2, 0.3)], UsdGeom.Tokens.constant)
    set_primvar(mesh.GetPrim(), "st", Sdf.ValueTypeNames.TexCoord2fArray,
                [(0, 0), (1, 0), (1, 1), (0, 1)], UsdGeom.Tokens.faceVarying)
    m = mesh_of(snapshot(stage, strict=True), "/quad")
    assert np.allclose(m.colors, [0.1, 0.2, 0.3])
    assert np.allclose(m.uvs, m.points[:, :2])                 # st == xy for the unit quad


def cube(stage, path, scheme):
    pts = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return define_mesh(stage, path, pts, [4] * 6, np.ravel(faces), subdivisionScheme=scheme)


def test_computed_normals_flat_and_smooth(stage):
    cube(stage, "/flat", UsdGeom.Tokens.none)
    cube(stage, "/smooth", UsdGeom.Tokens.catmullClark)
    snap = snapshot(stage, strict=True)
    flat = mesh_of(snap, "/flat")
    assert len(flat.points) == 24
    n = triangle_normals(flat)
    n /= np.linalg.norm(n, axis=1)[:, None]
    for t, tri in enumerate(flat.indices):                    # flat: every corner = face normal
        assert np.allclose(flat.normals[tri], n[t], atol=1e-6)
    smooth = mesh_of(snap, "/smooth")
    assert len(smooth.points) == 8
    assert np.allclose(smooth.normals, smooth.points / np.sqrt(3), atol=1e-6)
    assert (np.einsum("ij,ij->i", triangle_normals(smooth), smooth.points[smooth.indices[:, 0]]) > 0).all()


def uv_sphere(rings=16, segments=32):
    """Shared-vertex lat-long sphere: pole triangles, quads between rings."""
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    ring_pts = np.stack([np.outer(np.sin(theta), np.cos(phi)), np.outer(np.sin(theta), np.sin(phi)),
                         np.repeat(np.cos(theta)[:, None], segments, 1)], -1).reshape(-1, 3)
    pts = np.vstack([[0, 0, 1], ring_pts, [0, 0, -1]])
    def v(r, j):
        return 1 + r * segments + j % segments
    counts, idx = [], []
    for j in range(segments):
        counts.append(3), idx.extend([0, v(0, j), v(0, j + 1)])
        counts.append(3), idx.extend([len(pts) - 1, v(rings - 2, j + 1), v(rings - 2, j)])
        for r in range(rings - 2):
            counts.append(4), idx.extend([v(r, j), v(r + 1, j), v(r + 1, j + 1), v(r, j + 1)])
    return pts, counts, idx


def test_smooth_normals_of_a_sphere_mesh_are_radial(stage):
    define_mesh(stage, "/ball", *uv_sphere())
    m = mesh_of(snapshot(stage, strict=True), "/ball")
    assert len(m.points) == 16 * 32 - 32 + 2
    radial = m.points / np.linalg.norm(m.points, axis=1)[:, None]
    error = np.degrees(np.arccos(np.clip((m.normals * radial).sum(1), -1, 1)))
    # area weighting tilts a ring towards its bigger (equator-side) faces: exact at the
    # poles and the equator, largest (< 1/4 of the 11.25° ring step) next to a pole
    assert error.max() < 180 / 16 / 4
    assert error[np.abs(m.points[:, 2]) < 1e-6].max() < 1e-3
    assert error[np.abs(m.points[:, 2]) < 0.75].max() < 0.6
    assert (np.einsum("ij,ij->i", triangle_normals(m), m.points[m.indices[:, 0]]) > 0).all()


def test_double_sided_and_holes(stage):
    mesh = two_quads(stage)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateHoleIndicesAttr([0])
    m = mesh_of(snapshot(stage, strict=True), "/pair")
    assert m.double_sided and set(m.face_ids.tolist()) == {1}


def _author_attr(stage, prim_path, name, type_name, value, interpolation=None):
    """Author ``name`` with a value type other than the schema's, as usd-wg's
    normalsTypes/pointsTypes do (``Get`` returns the authored value)."""
    prim_spec = stage.GetRootLayer().GetPrimAtPath(prim_path)
    if name in prim_spec.attributes:
        prim_spec.RemoveProperty(prim_spec.attributes[name])
    spec = Sdf.AttributeSpec(prim_spec, name, type_name)
    spec.default = value
    if interpolation:
        spec.SetInfo("interpolation", interpolation)


def test_points_and_normals_of_any_vec3_role_and_precision_are_read(stage):
    quad(stage, "/q")
    _author_attr(stage, "/q", "points", Sdf.ValueTypeNames.Color3dArray,
                 Vt.Vec3dArray([(0, 0, 2), (3, 0, 2), (3, 1, 2), (0, 1, 2)]))
    _author_attr(stage, "/q", "normals", Sdf.ValueTypeNames.Double3Array,
                 Vt.Vec3dArray([(0, 0.6, 0.8)] * 4), UsdGeom.Tokens.vertex)
    m = mesh_of(snapshot(stage, strict=True), "/q")
    assert np.allclose(sorted(map(tuple, m.points)), [(0, 0, 2), (0, 1, 2), (3, 0, 2), (3, 1, 2)])
    assert np.allclose(m.normals, [0, 0.6, 0.8])


def test_scalar_normals_are_reported_and_computed(stage):
    for path, type_name, value in (("/int", Sdf.ValueTypeNames.Int, 7),
                                   ("/one", Sdf.ValueTypeNames.Normal3f, Gf.Vec3f(0, 1, 0)),
                                   ("/dbl", Sdf.ValueTypeNames.DoubleArray, Vt.DoubleArray([.1] * 4))):
        quad(stage, path)
        _author_attr(stage, path, "normals", type_name, value)
    snap = snapshot(stage)
    for path in ("/int", "/one", "/dbl"):
        assert np.allclose(mesh_of(snap, path).normals, [0, 0, 1])     # flat computed: +Z
    assert sorted(w.split(":")[0] for w in snap.warnings) == \
        ["</dbl>.normals", "</int>.normals", "</one>.normals"]
    assert "</int>.normals: authored as int, expected normal3f[]; normals computed" in \
        snap.warnings
