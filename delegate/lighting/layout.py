"""Lights → shader uniforms and the shadow-atlas layout (GL-free, testable).

Every shadowed light gets tiles in one R32F atlas: 1 orthographic tile for a distant
light fitted to the casters' bounding sphere, 6 perspective 90° faces (GL cube-face
order) for local lights (sphere/point, rect, disk, spots). Dome lights become an ambient
radiance given by its 9 SH coefficients (``u_ambient_sh``, ``glsl/include/dome.glsl``).
At most ``MAX_LIGHTS`` lights are shaded; extras are dropped with a
warning (the brightest kept).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..geometry.camera_math import frustum_matrix, look_at, ortho_matrix
from ..shading.dome import uniform_sh
from ..shading.sh import SH_COEFFICIENT_COUNT, face_view_matrix
from ..snapshot import LightData, LightType
from .dome_samples import cone_tan, merge
from .kinds import cone_cosines, glsl_id, kind_of, soft

log = logging.getLogger(__name__)

MAX_LIGHTS = 16                    # shaded lights: the stage's and a dome's samples
MAX_SHADOW_TILES = MAX_LIGHTS * 6   # every light a cube's six faces
ATLAS_COLUMNS = 6     # the atlas is at most this many of its largest tiles wide
DOME_TILE_SHARE = 4   # a dome sample's tiles: this fraction of the shadow map size
MIN_TILE_SIZE = 64
# Local-light shadow near plane as a fraction of the casters' radius.
NEAR_FRACTION = 1e-3
FOCUS_MARGIN = 1.25   # the focus tile's sphere around the focus
FOCUS_GAIN = 2.0      # a focus tile only where its texels are this much finer


@dataclass
class LightLayout:
    lights: list[LightData]
    ambient_sh: np.ndarray        # (9, 3): the domes' radiance SH (× diffuse), world space
    tiles: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (light, clip_from_world)
    first_tile: list[int] = field(default_factory=list)
    texel_world: list[float] = field(default_factory=list)
    tile_size: int = 0
    dome: LightData | None = None  # the dome drawn as the background (the first)
    caster_radius: float = 0.0     # the casters' bounding sphere (world units)
    # per light: a second, finer tile fitted to the focus (what the camera sees closely),
    # looked up first where it holds the point (-1: none), and its texel size
    focus_tile: list[int] = field(default_factory=list)
    focus_texel: list[float] = field(default_factory=list)
    tile_texels: list[float] = field(default_factory=list)   # per tile (shadow proxies)
    tile_sizes: list[int] = field(default_factory=list)      # per tile: texels per side
    rects: list = field(default_factory=list)   # per tile (x, y, size) in the atlas
    atlas_size: tuple = (1, 1)                  # (width, height) of the packed atlas

    def pack(self):
        """Place the tiles in the atlas: shelves of decreasing size, each no wider than
        ATLAS_COLUMNS tiles of the largest."""
        if not self.tiles:
            self.rects, self.atlas_size = [], (1, 1)
            return
        largest = max(self.tile_sizes)
        width = largest * min(ATLAS_COLUMNS, len(self.tiles))
        order = sorted(range(len(self.tiles)), key=lambda t: -self.tile_sizes[t])
        rects = [None] * len(self.tiles)
        x = y = shelf = 0
        for t in order:
            s = self.tile_sizes[t]
            if x + s > width:
                x, y = 0, y + shelf
                shelf = 0
            rects[t] = (x, y, s)
            x += s
            shelf = max(shelf, s)
        self.rects, self.atlas_size = rects, (width, y + shelf)

    def _reach(self) -> list[float]:
        """How far a soft shadow's blocker search reaches: a directional light's casters
        lie within their bounding sphere's diameter; a local light's between it and x (0)."""
        return [2.0 * self.caster_radius if kind_of(light).directional else 0.0
                for light in self.lights]

    @property
    def dome_sample_count(self) -> int:
        return sum(1 for light in self.lights if light.light_type == LightType.DOME_SAMPLE)

    def uniforms(self) -> dict[str, object]:
        """Name → value (lists for arrays) for the ``lights.glsl`` uniform block."""
        n = len(self.lights)
        pad = MAX_LIGHTS - n
        def vec3s(vals):
            return [tuple(float(x) for x in v) for v in vals] + [(0.0, 0.0, 0.0)] * pad
        axes, powers, cones = [], [], []
        for light in self.lights:
            axis, power = kind_of(light).pack(light)
            axes.append(axis)
            powers.append(power)
            cones.append((*cone_cosines(light), 1.0 if light.is_spot else 0.0))
        mats = [m for _, m in self.tiles] + [np.eye(4)] * (MAX_SHADOW_TILES - len(self.tiles))
        return {
            "u_light_count": n,
            "u_light_type": [glsl_id(light) for light in self.lights] + [0] * pad,
            "u_light_pos": vec3s([light.position for light in self.lights]),
            "u_light_axis": vec3s(axes),
            "u_light_power": vec3s(powers),
            "u_light_cone": vec3s(cones),
            "u_light_shape": [tuple(float(v) for v in kind_of(light).shape(light))
                              for light in self.lights] + [(0.0, 0.0, 0.0, 0.0)] * pad,
            "u_light_weights": [(light.diffuse, light.specular) for light in self.lights]
            + [(0.0, 0.0)] * pad,
            "u_light_shadow_tile": self.first_tile + [-1] * pad,
            "u_light_texel_world": self.texel_world + [0.0] * pad,
            "u_light_focus_tile": self.focus_tile + [-1] * pad,
            "u_light_focus_texel": self.focus_texel + [0.0] * pad,
            "u_light_soft": [(*kind_of(light).size(light), reach) for light, reach in
                             zip(self.lights, self._reach())] + [(0.0, 0.0, 0.0)] * pad,
            "u_shadow_clip_from_world": np.stack([m.T for m in mats]).astype("f4").tobytes(),
            "u_shadow_tile_rect": [tuple(r) for r in self.rects]
            + [(0, 0, 1)] * (MAX_SHADOW_TILES - len(self.rects)),
            "u_shadow_atlas_size": tuple(self.atlas_size),
        }

    def ambient_uniforms(self) -> dict[str, object]:
        """The domes' SH for ``include/dome.glsl`` (the passes that light surfaces)."""
        return {"u_ambient_sh": [tuple(float(x) for x in row) for row in self.ambient_sh]}

    def loop_uniforms(self) -> dict[str, object]:
        """Where a dome's samples lie among the lights (``light_loop.glsl``)."""
        if not self.dome_sample_count:
            return {}
        return {"u_dome_first": len(self.lights) - self.dome_sample_count,
                "u_dome_count": self.dome_sample_count}

    def light_defines(self) -> dict[str, int]:
        """The light loop's compile-time description (``glsl/include/light_loop.glsl``):
        count, each light's GLSL type, shadowed flag and whether it is a dome's sample,
        the first shadowed light."""
        stage = len(self.lights) - self.dome_sample_count     # a dome's samples come last
        d = {"LIGHT_COUNT": stage, "DOME_SAMPLE_COUNT": self.dome_sample_count}
        for k, light in enumerate(self.lights[:stage]):
            d[f"LIGHT{k}_TYPE"] = glsl_id(light)
            d[f"LIGHT{k}_SHADOWED"] = int(self.first_tile[k] >= 0)
            d[f"LIGHT{k}_SOFT"] = int(self.first_tile[k] >= 0 and soft(light))
        d["FIRST_SHADOWED_LIGHT"] = next((k for k, t in enumerate(self.first_tile[:stage])
                                          if t >= 0), -1)
        return d

    def tile_uniforms(self) -> dict[str, object]:
        """``uniforms()`` plus the tile → light table of the passes that draw every tile
        in one instanced draw (shadow, thickness peel)."""
        u = self.uniforms()
        u["u_tile_count"] = len(self.tiles)
        u["u_tile_light"] = [light for light, _ in self.tiles] + \
            [0] * (MAX_SHADOW_TILES - len(self.tiles))
        return u

    def tile_rect(self, tile: int) -> tuple[int, int, int, int]:
        """(x, y, width, height) of an atlas tile in texels."""
        x, y, s = self.rects[tile]
        return x, y, s, s

    def tile_keys(self, casters_key) -> list[tuple]:
        """Per atlas tile: what its shadow map depends on (light, matrix, casters)."""
        lights = self.key()
        return [(tuple(self.rects[i]), self.atlas_size, i, lights[light], m.tobytes(),
                 casters_key) for i, (light, m) in enumerate(self.tiles)]

    def band_keys(self, tile_keys) -> list[tuple]:
        """Per light: what its accumulation band depends on (the light, its shadow tiles)."""
        lights = self.key()
        out = []
        for index, first in enumerate(self.first_tile):
            tiles = [tile_keys[i] for i, (light, _) in enumerate(self.tiles) if light == index]
            out.append((lights[index], first, tuple(tiles)))
        return out

    def key(self) -> tuple:
        """Changes whenever anything the shadow/accumulation passes depend on changes."""
        return tuple((light.prim_path, light.light_type, light.world_from_light.tobytes(),
                      light.irradiance, light.intensity, light.cone_angle, light.cone_softness,
                      light.shadow) for light in self.lights)


def shadowless_local_lights(layout: LightLayout) -> list[str]:
    """Paths of the shaded sphere/rect/disk lights without a shadow map: they light the
    surface but add no translucency (the seed's term reads its thickness from the light's
    shadow map; the tsm capture serves distant lights only)."""
    return [light.prim_path for light, tile in zip(layout.lights, layout.first_tile)
            if tile < 0 and kind_of(light).shadow_faces == 6]


def sample_lights(dome: LightData, count: int) -> list[LightData]:
    """The dome as ``count`` directional lights: its median cut merged (dome_samples.py),
    each carrying its cell's irradiance × the dome's diffuse multiplier, shadowed as the
    dome is. None when the dome has no cut."""
    if not dome.samples:
        return []
    out = []
    for k, row in enumerate(merge(np.asarray(dome.samples, float), count)):
        d, e = row[:3], row[3:6] * dome.diffuse
        m = look_at(np.zeros(3), -d, _any_up(d))      # +Z (to_light) along d
        out.append(LightData(f"{dome.prim_path}:sample{k}", LightType.DOME_SAMPLE, m,
                             (1.0, 1.0, 1.0), (0.0, 0.0, 0.0),
                             irradiance=tuple(float(x) for x in e), shadow=dome.shadow,
                             specular=0.0, cone_tan=cone_tan(row[6])))
    return out


def dome_sh(light: LightData) -> np.ndarray:
    """The dome's radiance SH (9, 3): as read, or of its uniform ``radiance``."""
    if light.sh_radiance:
        return np.asarray(light.sh_radiance, float)
    return uniform_sh(light.radiance)


def layout_lights(lights, caster_bounds, shadow_map_size: int,
                  dome_samples: int = 0, focus=None) -> LightLayout:
    """Choose the shaded lights and place their shadow tiles around ``caster_bounds``; the
    first dome with a median cut also becomes ``dome_samples`` directional lights.
    ``focus`` (centre, radius): what the camera sees closely, given finer tiles."""
    dome = [light for light in lights if kind_of(light).ambient]
    shaded = [light for light in lights if not kind_of(light).ambient]
    count = dome_samples
    while count and len(shaded) + count > MAX_LIGHTS and count > 1:
        count //= 2                  # the stage's own lights first: fewer, wider cells
    if count != dome_samples and dome:
        log.warning("%d lights and a dome: the dome as %d samples, not %d", len(shaded),
                    count, dome_samples)
    samples = sample_lights(dome[0], count) if dome and count else []
    room = MAX_LIGHTS - len(samples)
    if len(shaded) > room:
        shaded.sort(key=lambda light: -float(np.sum(light.irradiance) + np.sum(light.intensity)))
        log.warning("%d lights: only the %d brightest are shaded", len(shaded), room)
        shaded = shaded[:room]
    shaded = shaded + samples
    ambient_sh = np.sum([dome_sh(light) * light.diffuse for light in dome], axis=0) if dome \
        else np.zeros((SH_COEFFICIENT_COUNT, 3))
    lo, hi = caster_bounds
    centre = (np.asarray(lo) + np.asarray(hi)) / 2.0
    radius = max(float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) / 2.0, 1e-6)
    layout = LightLayout(lights=shaded, ambient_sh=ambient_sh, tile_size=shadow_map_size,
                         dome=dome[0] if dome else None, caster_radius=radius)
    for light in shaded:
        if not light.shadow:
            layout.first_tile.append(-1)
            layout.texel_world.append(0.0)
            layout.focus_tile.append(-1)
            layout.focus_texel.append(0.0)
            continue
        layout.first_tile.append(len(layout.tiles))
        index = len(layout.first_tile) - 1
        size = light_tile_size(light, shadow_map_size)
        if kind_of(light).directional:
            _add_tile(layout, index, _distant_clip(light, centre, radius),
                      2.0 * radius / size, size)
        else:
            for face in range(6):       # 90° faces: 2 units per side at unit distance
                _add_tile(layout, index, _face_clip(light.position, face, centre, radius),
                          2.0 / size, size)
        layout.texel_world.append(layout.tile_texels[layout.first_tile[-1]])
        _add_focus(layout, index, light, focus, centre, radius, size)
    layout.pack()
    return layout


def light_tile_size(light: LightData, shadow_map_size: int) -> int:
    """Texels per side of a light's shadow tiles: the setting's, a dome sample's
    DOME_TILE_SHARE of it (its shadow is a soft cone's: a penumbra of many texels)."""
    if light.light_type == LightType.DOME_SAMPLE:
        return max(MIN_TILE_SIZE, shadow_map_size // DOME_TILE_SHARE)
    return shadow_map_size


def _add_tile(layout, light: int, clip, texel: float, size: int):
    layout.tiles.append((light, clip))
    layout.tile_texels.append(texel)
    layout.tile_sizes.append(size)


def _add_focus(layout, index: int, light, focus, centre, radius, size: int):
    """A finer tile fitted to the focus sphere (a margin around it) when its texels beat
    the light's own tiles there by more than FOCUS_GAIN: a floor's extent no longer
    coarsens the shadows on the figure standing on it."""
    layout.focus_tile.append(-1)
    layout.focus_texel.append(0.0)
    if focus is None:
        return
    f_centre, f_radius = np.asarray(focus[0], float), float(focus[1]) * FOCUS_MARGIN
    if kind_of(light).directional:
        texel = 2.0 * f_radius / size
        if texel * FOCUS_GAIN > layout.texel_world[index]:
            return
        clip = focus_clip(light.to_light, f_centre, f_radius, centre, radius)
    else:
        made = perspective_clip(light.position, f_centre, f_radius)
        if made is None:
            return
        clip, tan_half = made
        texel = 2.0 * tan_half / size                 # per unit distance
        if texel * FOCUS_GAIN > layout.texel_world[index]:
            return
    layout.focus_tile[-1] = len(layout.tiles)
    layout.focus_texel[-1] = texel
    _add_tile(layout, index, clip, texel, size)


def focus_clip(to_light, f_centre, f_radius, centre, radius) -> np.ndarray:
    """Orthographic clip_from_world along −to_light holding the focus sphere laterally and
    every caster (the bounding sphere ``centre``, ``radius``) in depth, so a caster outside
    the focus still shadows it."""
    axis = np.asarray(to_light, np.float64)
    reach = float(np.dot(np.asarray(centre) - f_centre, axis)) + radius   # casters towards
    eye = f_centre + axis * (max(reach, f_radius) + f_radius)             # the light
    view = np.linalg.inv(look_at(eye, f_centre, _any_up(axis)))
    depth = float(np.linalg.norm(eye - f_centre))
    far = depth + max(radius + float(np.linalg.norm(np.asarray(centre) - f_centre)), f_radius)
    return ortho_matrix(-f_radius, f_radius, -f_radius, f_radius, f_radius * 0.5, far) @ view


def _distant_clip(light: LightData, centre, radius) -> np.ndarray:
    return distant_clip(light.to_light, centre, radius)


def distant_clip(to_light, centre, radius) -> np.ndarray:
    """Orthographic clip_from_world looking along −to_light at a bounding sphere (the
    shadow tile of a distant light, and the tsm capture's)."""
    axis = np.asarray(to_light, np.float64)
    eye = centre + axis * (2.0 * radius)
    view = np.linalg.inv(look_at(eye, centre, _any_up(axis)))
    return ortho_matrix(-radius, radius, -radius, radius, radius * 0.5, radius * 3.5) @ view


def perspective_clip(position, centre, radius, margin: float = 1.0):
    """(clip_from_world, tan of the half field) of a square perspective view from
    ``position`` that holds the bounding sphere (``margin`` × its angle), or None when the
    point lies inside it (no one view holds it)."""
    position, centre = np.asarray(position, np.float64), np.asarray(centre, np.float64)
    to = centre - position
    dist = float(np.linalg.norm(to))
    if dist <= radius * margin:
        return None
    tan_half = radius * margin / np.sqrt(dist * dist - (radius * margin) ** 2)
    view = np.linalg.inv(look_at(position, centre, _any_up(to / dist)))
    near, far = max(dist - radius * margin, dist * 1e-4), dist + radius * margin
    return frustum_matrix(-tan_half, tan_half, -tan_half, tan_half, near, far) @ view, tan_half


def _face_clip(position, face: int, centre, radius) -> np.ndarray:
    far = float(np.linalg.norm(np.asarray(position) - centre)) + radius * 1.01
    near = max(radius * NEAR_FRACTION, 1e-6)
    translate = np.eye(4)
    translate[:3, 3] = -np.asarray(position)
    return frustum_matrix(-1, 1, -1, 1, near, far) @ face_view_matrix(face) @ translate


def _any_up(axis) -> np.ndarray:
    return np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
