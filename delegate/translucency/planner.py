"""The per-prim translucency plans of a Renderer (the Hydra analogue: decided at sync from
what the scene says, cached with the prim's versions, re-decided only when an input moved).
Equal prims in one view bin are decided once; explicit settings win.
What it gathers per prim: docs/model.md § delegate/translucency/planner.py.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geometry.measure import inward_chords
from ..lighting.kinds import kind_of
from ..shading.medium import surface_albedo
from .plan import (
    PrimInputs,
    PrimPlan,
    choose,
    closure_view,
    estimate_errors,
    slab_factors,
)
from .slots import tsm_lights
from .tiers import TIERS, tier_names

PIXEL_STEP = 2 ** 0.125        # pixels per unit re-decide after moving by this factor
DIRECTION_STEP = np.radians(0.5)  # light directions re-decide after this turn
VIEW_STEP = np.radians(8.0)    # the view direction after this one (a prim's estimate
                               # barely moves with it; prims spread over the frame share)


@dataclass
class _Shape:
    topology: int
    chords: np.ndarray             # object units
    normals: np.ndarray            # object space, outward
    widths: np.ndarray             # object units: the part's lateral half-size
    areas: np.ndarray = None       # object units²
    seen: np.ndarray = None        # share of the outward hemisphere that sees the mesh
    digest: str = ""               # of the measured mesh (equal meshes share estimates)


@dataclass
class _FrameInputs:
    """What moves per frame, for all prims at once: centres, radii, pixels per unit, view
    directions, and per light its direction and irradiance at each prim."""
    radius: np.ndarray
    px: np.ndarray
    to_eye: np.ndarray
    to_light: list              # per light (N, 3)
    irradiance: list            # per light (N,)
    bins: list

    @classmethod
    def of(cls, view, placements, lights) -> _FrameInputs:
        c = np.array([p[0] for p in placements], float).reshape(-1, 3)
        radius = np.array([p[1] for p in placements], float)
        cam = view.camera
        eye, back = cam.world_from_camera[:3, 3], _unit(cam.world_from_camera[:3, 2])
        if cam.projection.name == "ORTHOGRAPHIC":
            px = np.full(len(c), view.width / max(cam.horizontal_aperture, 1e-30))
            to_eye = np.repeat(back[None], len(c), axis=0)
        else:
            depth = np.maximum((c - eye) @ -back, max(cam.near, 1e-30))
            px = view.width * cam.focal_length / max(cam.horizontal_aperture, 1e-30) / depth
            to_eye = _units(eye - c)
        to_light, irradiance = [], []
        for light in lights:              # each light's numpy twin (lighting/kinds.py)
            to, e = kind_of(light).sample(light, c)
            to_light.append(to)
            irradiance.append(e.mean(axis=1))
        bins = [np.round(np.log(np.maximum(px, 1e-30)) / np.log(PIXEL_STEP)).astype(int)
                .tolist(), [tuple(b) for b in np.round(to_eye / VIEW_STEP).astype(int).tolist()]]
        for d, e in zip(to_light, irradiance):
            bins.append([tuple(b) for b in np.round(d / DIRECTION_STEP).astype(int).tolist()])
            bins.append(_two_figures(e).tolist())
        return cls(radius, px, to_eye, to_light, irradiance, bins)

    def key(self, k: int) -> tuple:
        return tuple(b[k] for b in self.bins)


class TranslucencyPlanner:
    """The plans of one Renderer's prims (its settings; ``rule``: the shared
    ``vertex_rule.VertexRule``). ``release`` forgets everything."""

    def __init__(self, settings, rule):
        self.settings = settings
        self.rule = rule
        self._shapes: dict[str, _Shape] = {}
        self._measures: dict[str, dict] = {}       # mesh digest → its measure (shared)
        self._radii: dict[str, tuple] = {}
        self._facts: dict[str, tuple] = {}
        self._plans: dict[str, tuple[tuple, PrimPlan]] = {}
        self._estimates: dict[tuple, dict] = {}   # shared by prims of one shape and size
        self._decisions: dict[tuple, PrimPlan] = {}
        self._placed: dict[tuple, tuple] = {}
        self._rotations: dict[str, tuple] = {}
        self.decided = 0               # plans (re)decided since creation (tests, stats)
        self._versions: dict = {}

    def plan(self, layout, prims, view, material_versions, alive=()) -> dict[str, PrimPlan]:
        """``prims``: (GpuMesh, MaterialData) of the translucent prims in view; ``alive``:
        the prim paths still on the stage (the others' plans are forgotten). What moves
        per frame (distance, view and light directions) is computed for all prims at once;
        a prim is re-decided only when its key changed."""
        st = self.settings
        self._versions = material_versions
        budget = st.plan_budget
        allowed = self._allowed(layout)
        if st.translucency_tier != "auto":          # one tier for every prim (as set)
            forced = st.translucency_tier if st.translucency_tier in allowed else allowed[-1]
            allowed, budget = (forced,), 0.0
        out = {}
        if not prims:
            return out
        frame = _FrameInputs.of(view, [self._placement(g) for g, _ in prims],
                                self._crossing_lights(layout))
        common = (budget, allowed, st.tsm_vertex_glow, st.translucency_model)
        versions = material_versions
        for k, (g, material) in enumerate(prims):
            key = (g.topology_version, g.transform_version, versions.get(material.prim_path),
                   frame.key(k), common)
            cached = self._plans.get(g.prim_path)
            if cached is not None and cached[0] == key:
                out[g.prim_path] = cached[1]
                continue
            previous = cached[1].tier if cached is not None else None
            shape = self._shape(g)
            shared = (material.prim_path, key[2:], shape.digest, self._rounded(g))
            # prims of one shape, material, size and view share the estimate, and with the
            # same previous tier the decision (a crowd of equal prims decides once)
            decision = (shared, previous, self._vertex_ok(g, material),
                        round(8.0 * np.log2(max(frame.radius[k] * frame.px[k], 1e-30))))
            plan = self._decisions.get(decision)
            if plan is None:
                est = self._estimates.get(shared)
                p = self._inputs(g, material, frame, k, measured=est is None)
                if est is None:
                    est = self._estimates[shared] = estimate_errors(p)
                plan = self._decisions[decision] = choose(
                    p, budget, previous, allowed, cube_max=st.cube_face_size,
                    proxy_max=st.proxy_triangles, estimates=est)
            if st.is_explicit("cube_face_size") or st.is_explicit("proxy_triangles"):
                plan = PrimPlan(plan.tier, st.cube_face_size if TIERS[plan.tier].glow else 0,
                                st.proxy_triangles if TIERS[plan.tier].glow else 0,
                                plan.estimates, plan.why + " (cube and proxy as set)",
                                plan.bounce)
            trans = material.translucent
            plan = dataclasses.replace(plan, self_view=closure_view(
                float(frame.radius[k]), trans.sigma_s_scene, trans.sigma_a_scene, shape.seen,
                shape.areas))
            self._plans[g.prim_path] = (key, plan)
            self.decided += 1
            out[g.prim_path] = plan
        if len(self._estimates) > 4 * max(len(prims), 64):
            self._estimates.clear()                # lights and views that have moved on
        if len(self._decisions) > 4 * max(len(prims), 64):
            self._decisions.clear()
        seen = {g.prim_path for g, _ in prims}
        gone = [p for p in self._plans if p not in seen and p not in alive]
        for path in gone:
            self._plans.pop(path)
            self._shapes.pop(path, None)
            self._radii.pop(path, None)
            self._facts.pop(path, None)
            self._rotations.pop(path, None)
        if gone:                                   # measures no prim's mesh has any more
            kept = {shape.digest for shape in self._shapes.values()}
            self._measures = {d: m for d, m in self._measures.items() if d in kept}
        return out

    def _inputs(self, g, material, frame, k: int, measured: bool = True) -> PrimInputs:
        """``measured`` False: without the thickness samples (the estimates are shared)."""
        chords, nw, widths, areas, slabs, seen = (np.zeros(0), np.zeros((0, 3)), None, None,
                                                  None, None)
        trans = material.translucent
        if measured:
            chords, nw, widths, areas, slabs = self._placed_shape(g, material)
            seen = self._shape(g).seen
        lights = tuple((frame.to_light[j][k], float(frame.irradiance[j][k]))
                       for j in range(len(frame.to_light)) if frame.irradiance[j][k] > 0.0)
        return PrimInputs(tuple(trans.sigma_s_scene), tuple(trans.sigma_a_scene), chords, nw,
                          float(frame.radius[k]), float(frame.px[k]), lights,
                          tuple(float(x) for x in surface_albedo(trans)),
                          tuple(frame.to_eye[k]), self._vertex_ok(g, material), widths, areas,
                          slabs, seen)

    def _placed_shape(self, g, material):
        """The measure in the world (chords, normals, widths, areas) and its slab factors,
        per shape, placement and material: all that does not move with light or view."""
        key = (self._shape(g).digest, self._rounded(g), material.prim_path,
               self._versions.get(material.prim_path))
        hit = self._placed.get(key)
        if hit is None:
            shape = self._shape(g)
            m = g.first_instance_world()[:3, :3]
            nw = shape.normals @ np.linalg.inv(m)
            nw /= np.maximum(np.linalg.norm(nw, axis=1, keepdims=True), 1e-30)
            stretch = np.linalg.norm(shape.normals @ m.T, axis=1)   # chord along −n, world
            chords = np.where(np.isfinite(shape.chords), shape.chords * stretch, np.inf)
            scale = abs(float(np.linalg.det(m))) ** (1.0 / 3.0)
            trans = material.translucent
            hit = self._placed[key] = (chords, nw, shape.widths * scale,
                                       shape.areas * scale ** 2,
                                       slab_factors(chords, trans.sigma_s_scene,
                                                    trans.sigma_a_scene))
            if len(self._placed) > 4096:
                self._placed.clear()
        return hit

    def _placement(self, g) -> tuple[np.ndarray, float]:
        """(box centre, bounding-sphere radius about it), world, per geometry and placement."""
        key = (g.geometry_version, g.transform_version)
        hit = self._radii.get(g.prim_path)
        if hit is not None and hit[0] == key:
            return hit[1]
        lo, hi = g.data.world_bounds()
        centre = (lo + hi) / 2.0
        d = g.data
        if d.instance_transforms is None and len(d.points):
            m = d.world_from_object
            pts = np.asarray(d.points, float) @ m[:3, :3].T + m[:3, 3]
            radius = float(np.sqrt(((pts - centre) ** 2).sum(axis=1).max()))
        else:
            radius = float(np.linalg.norm(hi - lo)) / 2.0
        value = (centre, max(radius, 1e-12))
        self._radii[g.prim_path] = (key, value)
        return value

    def _allowed(self, layout) -> tuple[str, ...]:
        captured = bool(tsm_lights(layout))
        return tuple(n for n in tier_names() if TIERS[n].available(self.settings, captured))

    def _crossing_lights(self, layout) -> list:
        """The lights that can cross a prim: shadowed ones (thickness from their shadow
        map) and those the capture serves."""
        tsm = set(tsm_lights(layout)) if self.settings.translucency_model == "tsm" else set()
        return [light for i, light in enumerate(layout.lights)
                if i in tsm or layout.first_tile[i] >= 0]

    def _rounded(self, g) -> tuple:
        """The first instance's rotation and scale, rounded (equal prims share estimates),
        per placement."""
        hit = self._rotations.get(g.prim_path)
        if hit is None or hit[0] != g.transform_version:
            hit = self._rotations[g.prim_path] = (g.transform_version,
                                                  _rounded(g.first_instance_world()[:3, :3]))
        return hit[1]

    def _vertex_ok(self, g, material) -> bool:
        """Whether the vertex gather qualifies, cached per geometry and material."""
        key = (g.geometry_version, g.transform_version,
               self._versions.get(material.prim_path))
        hit = self._facts.get(g.prim_path)
        if hit is not None and hit[0] == key:
            return hit[1]
        ok = self.rule.qualifies(g, material)
        self._facts[g.prim_path] = (key, ok)
        return ok

    def _shape(self, g) -> _Shape:
        """The thickness measure of the prim's mesh, once per topology: shared by equal
        meshes, and kept on disk (``render/proxy_cache.py``) for the next process."""
        shape = self._shapes.get(g.prim_path)
        if shape is None or shape.topology != g.topology_version:
            from ..geometry import disk_cache as proxy_cache
            d = g.data
            digest = proxy_cache.measure_key(d.points, d.indices)
            m = self._measures.get(digest)          # an equal mesh was measured already
            if m is None:
                m = proxy_cache.load_measure(digest)
                if m is None:
                    chords, normals, _, widths, areas, seen = inward_chords(d.points,
                                                                            d.indices)
                    m = {"chords": chords, "normals": normals, "widths": widths,
                         "areas": areas, "seen": seen}
                    proxy_cache.store_measure(digest, **m)
                self._measures[digest] = m
            shape = self._shapes[g.prim_path] = _Shape(g.topology_version, m["chords"],
                                                       m["normals"], m["widths"], m["areas"],
                                                       m["seen"], digest)
        return shape

    def release(self):
        self._plans.clear()
        self._shapes.clear()
        self._measures.clear()
        self._radii.clear()
        self._facts.clear()
        self._estimates.clear()
        self._decisions.clear()
        self._rotations.clear()
        self._placed.clear()


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.array([0.0, 0.0, 1.0])


def _units(v) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), np.array([[0.0, 0.0, 1.0]]))


def _two_figures(x) -> np.ndarray:
    """``x`` rounded to two significant figures (irradiance bins)."""
    x = np.asarray(x, float)
    e = np.floor(np.log10(np.maximum(np.abs(x), 1e-300)))
    return np.round(x / 10.0 ** (e - 1)) * 10.0 ** (e - 1)


def _rounded(m) -> tuple:
    return tuple(float(f"{x:.3g}") for x in np.asarray(m, float).ravel())
