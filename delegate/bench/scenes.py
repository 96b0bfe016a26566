"""The accuracy suite's scenes, built directly as SceneSnapshots (no USD, no GL).

Geometry is in scene units of ``mm_per_unit`` millimetres, so the per-mm Jensen
coefficients keep their meaning; every scene is centred, seen from +Z, and lit by distant
lights named by their angle to the view (``LIGHT_ANGLES``). The Stanford bunny and dragon
(``ASSET_SCENES``) are scaled to 4 mm across and closed (``fill_holes_fan``), never
deformed. The suite: docs/accuracy.md."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ..geometry.camera_math import look_at
from ..shading.presets import PRESETS, diffuse_reflectance
from ..snapshot import (
    CameraData,
    LightData,
    LightType,
    MaterialData,
    MeshData,
    PreviewSurfaceData,
    Projection,
    SceneSnapshot,
    TranslucentData,
)

IRRADIANCE = 3.0                  # W/m²: a white Lambert surface facing it reads 3/π ≈ 0.95
LIGHT_ANGLES = {"front": 30.0, "grazing": 90.0, "back": 160.0}   # degrees from the camera
MATERIAL_PATH = "/Looks/translucent"
LOW_ALBEDO = "ketchup"            # the suite's low-albedo material
ASSET_SCENES = {"bunny": "stanford_bunny/bun_zipper_res2.ply",
                "dragon": "stanford_dragon_res3/dragon_vrip_res3.ply"}
ASSET_MM_PER_UNIT = 2.0           # half-extent 1 unit = 2 mm: the objects are 4 mm across


@dataclass(frozen=True)
class SuiteScene:
    name: str
    mesh: MeshData
    camera: CameraData
    mm_per_unit: float


def triangle_mesh(path: str, tm: trimesh.Trimesh, smooth: bool = True) -> MeshData:
    if not smooth:
        tm = tm.copy()
        tm.unmerge_vertices()
        normals = np.repeat(tm.face_normals, 3, axis=0)
        verts = tm.vertices[tm.faces.reshape(-1)]
        faces = np.arange(len(verts)).reshape(-1, 3)
    else:
        verts, faces, normals = tm.vertices, tm.faces, tm.vertex_normals
    n = len(verts)
    return MeshData(path, verts, normals, faces, np.full((n, 3), 0.5), np.ones(n),
                    np.arange(len(faces)), np.eye(4), material_path=MATERIAL_PATH)


def camera(distance: float = 6.0, half_width: float = 1.3, elevation_deg: float = 0.0,
           name: str = "/cam") -> CameraData:
    """Perspective camera on +Z (raised by ``elevation_deg``) framing ±half_width."""
    e = np.radians(elevation_deg)
    eye = np.array([0.0, np.sin(e), np.cos(e)]) * distance
    focal = 5.0
    aperture = 2.0 * half_width * focal / distance
    return CameraData(name, look_at(eye, [0, 0, 0], [0, 1, 0]), Projection.PERSPECTIVE,
                      focal, aperture, aperture, near=0.1, far=100.0)


def build_scene(name: str) -> SuiteScene:
    if name == "sphere":
        mesh = triangle_mesh("/World/sphere", trimesh.creation.icosphere(5, radius=1.0))
        return SuiteScene(name, mesh, camera(), 2.0)
    if name == "torus":  # lying in the XZ plane; a low back light crosses tube, hole, tube
        tm = trimesh.creation.torus(major_radius=0.8, minor_radius=0.35, major_sections=96,
                                    minor_sections=48)
        tm.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        return SuiteScene(name, triangle_mesh("/World/torus", tm), camera(elevation_deg=35.0),
                          2.0)
    if name == "slab":
        tm = trimesh.creation.box([1.8, 1.8, 0.3])
        return SuiteScene(name, triangle_mesh("/World/slab", tm, smooth=False), camera(), 2.0)
    if name == "fin":
        tm = trimesh.creation.box([0.6, 1.8, 0.04])
        tm.apply_transform(trimesh.transformations.rotation_matrix(np.radians(60), [0, 1, 0]))
        return SuiteScene(name, triangle_mesh("/World/fin", tm, smooth=False), camera(), 2.0)
    if name in ASSET_SCENES:
        tm = closed_asset_mesh(name)
        return SuiteScene(name, triangle_mesh(f"/World/{name}", tm), camera(), ASSET_MM_PER_UNIT)
    raise KeyError(f"unknown suite scene {name!r}")


def asset_path(name: str):
    from .speed import shared_assets_dir
    return shared_assets_dir() / ASSET_SCENES[name]


def available_assets() -> tuple[str, ...]:
    """The asset scenes whose files are present (../shared/assets)."""
    return tuple(n for n in ASSET_SCENES if asset_path(n).is_file())


def closed_asset_mesh(name: str) -> trimesh.Trimesh:
    """The asset centred at the origin, scaled to a half-extent of 1, holes closed."""
    path = asset_path(name)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: suite asset not found (../shared/assets)")
    tm = trimesh.load(str(path), force="mesh", process=True)
    tm.remove_unreferenced_vertices()
    tm = fill_holes_fan(tm)
    tm.apply_translation(-tm.bounds.mean(axis=0))
    tm.apply_scale(1.0 / (float(np.max(tm.extents)) / 2.0))
    return tm


def boundary_holes(faces: np.ndarray) -> list[np.ndarray]:
    """Boundary edges (used by one face; (k, 2), each in its face's winding) grouped into
    holes: the connected components of the boundary-edge graph."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    undirected = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(undirected, axis=0, return_inverse=True, return_counts=True)
    boundary = directed[counts[inverse.reshape(-1)] == 1]
    if len(boundary) == 0:
        return []
    n = int(faces.max()) + 1
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), (n, n))
    _, label = connected_components(graph, directed=False)
    return [boundary[label[boundary[:, 0]] == k] for k in np.unique(label[boundary[:, 0]])]


def fill_holes_fan(tm: trimesh.Trimesh) -> trimesh.Trimesh:
    """Close every hole by a fan from a new vertex at the centroid of its boundary
    vertices: one triangle (v, u, c) per boundary edge u→v, wound against the edge's face
    (so each new triangle agrees with its neighbour's orientation). A hole whose boundary
    is an open path u₀→…→u_k (its closing edge is non-manifold: shared by 3 faces, so not
    a boundary edge) also gets the closing triangle (u₀, u_k, c)."""
    holes = boundary_holes(np.asarray(tm.faces))
    if not holes:
        return tm
    verts, faces = [np.asarray(tm.vertices)], [np.asarray(tm.faces)]
    n = len(tm.vertices)
    for edges in holes:
        verts.append(tm.vertices[np.unique(edges)].mean(axis=0, keepdims=True))
        fan = np.c_[edges[:, 1], edges[:, 0], np.full(len(edges), n)]
        starts = np.setdiff1d(edges[:, 0], edges[:, 1])
        ends = np.setdiff1d(edges[:, 1], edges[:, 0])
        if len(starts) == 1 and len(ends) == 1:
            fan = np.r_[fan, [[starts[0], ends[0], n]]]
        faces.append(fan)
        n += 1
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


def translucent_material(preset: str, ior: float = 1.0) -> MaterialData:
    """A preset at the given η. Tier A (null boundary) compares at η = 1, so the Lambert
    albedo of the direct term is the dipole R_d recomputed for η = 1."""
    p = PRESETS[preset]
    diffuse = diffuse_reflectance(p.sigma_s, p.sigma_a, ior)
    return MaterialData(MATERIAL_PATH, PreviewSurfaceData(diffuse_color=diffuse,
                                                          specular_color=(0, 0, 0),
                                                          use_specular_workflow=True),
                        TranslucentData(p.sigma_s, p.sigma_a, ior, diffuse))


def light_towards(angle_deg: float, elevation_deg: float = 0.0,
                  irradiance: float = IRRADIANCE) -> LightData:
    """A distant light ``angle_deg`` from the camera direction (+Z) about +Y."""
    a, e = np.radians(angle_deg), np.radians(elevation_deg)
    to_light = np.array([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)])
    m = look_at([0, 0, 0], -to_light, [0, 1, 0])
    return LightData("/light", LightType.DISTANT, m, (1, 1, 1), (0, 0, 0),
                     irradiance=(irradiance,) * 3)


def suite_snapshot(scene: SuiteScene, light: LightData, material: MaterialData) -> SceneSnapshot:
    translucent = material.translucent
    if translucent is not None and translucent.mm_per_unit != scene.mm_per_unit:
        import dataclasses
        translucent = dataclasses.replace(translucent, mm_per_unit=scene.mm_per_unit)
        material = dataclasses.replace(material, translucent=translucent)
    return SceneSnapshot(f"<suite:{scene.name}>", 0.0, scene.mm_per_unit / 1000.0, "Y",
                         (scene.mesh,), (light,), {material.prim_path: material},
                         {scene.camera.prim_path: scene.camera})


def suite_light(scene_name: str, light_name: str) -> LightData:
    elevation = 15.0 if scene_name == "torus" else 0.0
    return light_towards(LIGHT_ANGLES[light_name], elevation)
