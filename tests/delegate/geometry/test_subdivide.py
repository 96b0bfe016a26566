"""Uniform Loop refinement: 4× triangles per level, a cube cage shrinks towards its
limit surface, boundaries stay put, attributes follow."""

import numpy as np
import trimesh

from delegate.geometry.subdivide import refine


def _geometry(tm):
    n = len(tm.vertices)
    return {"points": tm.vertices.astype(np.float32), "normals": tm.vertex_normals,
            "indices": tm.faces.astype(np.uint32), "colors": np.full((n, 3), 0.5, np.float32),
            "opacity": np.ones(n, np.float32), "face_ids": np.arange(len(tm.faces)),
            "uvs": None, "double_sided": False}


def test_levels_multiply_triangles_and_smooth_a_cube():
    cube = trimesh.creation.box((2, 2, 2))
    for level, name in ((0, "low"), (1, "medium"), (2, "high")):
        g = refine(_geometry(cube), name)
        assert len(g["indices"]) == len(cube.faces) * 4 ** level
    g = refine(_geometry(cube), "high")
    r = np.linalg.norm(g["points"], axis=1)
    assert r.max() < np.sqrt(3) * 0.8            # corners pulled in
    assert trimesh.Trimesh(g["points"], g["indices"]).is_watertight
    assert trimesh.Trimesh(g["points"], g["indices"]).volume > 0   # winding kept


def test_boundary_vertices_stay_and_attributes_follow():
    quad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    g = _geometry(quad)
    g["uvs"] = quad.vertices[:, :2].astype(np.float32)
    out = refine(g, "medium")
    np.testing.assert_allclose(out["points"][:4], quad.vertices)
    np.testing.assert_allclose(out["uvs"], out["points"][:, :2], atol=1e-6)   # planar: uv = xy
