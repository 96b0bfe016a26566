"""Tessellation of the implicit UsdGeom shapes, in object space. No pxr.

Every function returns ``(points (V,3), normals (V,3), tris (T,3), uvs (V,2))`` as
float64/int64 arrays with counter-clockwise triangles seen from outside. Curved parts get
smooth (analytic) normals, caps and cube faces flat ones. ``axis`` is the shape's spine
("X", "Y" or "Z"); shapes are built about Z and rotated by a cyclic axis permutation.
"""

from __future__ import annotations

import numpy as np

# Segments around a full circle. With 64 the sagitta of a unit circle is 1-cos(π/64)
# = 0.12 %, and a lat-long quad's centre is within 1-cos²(π/64) = 0.24 % of the sphere.
SEGMENTS = 96  # around the axis: max normal error of the interpolated sphere ≈ 0.5%

_TO_AXIS = {"Z": [0, 1, 2], "X": [2, 0, 1], "Y": [1, 2, 0]}


def _along(axis: str, *arrays):
    order = _TO_AXIS[axis]
    return tuple(a[:, order] for a in arrays)


def _grid(rings: int, segments: int) -> np.ndarray:
    """Triangles of a (rings+1) × (segments+1) vertex grid, row-major."""
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = (i * (segments + 1) + j).ravel()
    b, c, d = a + segments + 1, a + 1, a + segments + 2
    return np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])


def _lat_long(theta: np.ndarray, z_offset: np.ndarray, radius: float, segments: int):
    """Rings at polar angles ``theta`` (from +Z), each shifted by ``z_offset``."""
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    n = np.stack([st * np.cos(phi), st * np.sin(phi), ct * np.ones_like(phi)], -1).reshape(-1, 3)
    p = radius * n + np.repeat(z_offset, segments + 1)[:, None] * [0.0, 0.0, 1.0]
    u, v = np.meshgrid(phi / (2 * np.pi), 1.0 - np.arange(len(theta)) / (len(theta) - 1))
    uv = np.stack([u.ravel(), v.ravel()], 1)
    tris = _grid(len(theta) - 1, segments)
    edge1, edge2 = p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]
    area2 = np.linalg.norm(np.cross(edge1, edge2), axis=1)
    return p, n, tris[area2 > 1e-14 * radius * radius], uv      # drop pole slivers


def sphere(radius: float, segments: int = SEGMENTS):
    theta = np.linspace(0.0, np.pi, segments // 2 + 1)
    return _lat_long(theta, np.zeros_like(theta), radius, segments)


def capsule(radius: float, height: float, axis: str = "Z", segments: int = SEGMENTS):
    """Hemispheres of ``radius`` on a cylinder of length ``height`` (the spine only)."""
    half = np.linspace(0.0, np.pi / 2, segments // 4 + 1)
    theta = np.concatenate([half, half + np.pi / 2])
    offset = np.where(np.arange(len(theta)) < len(half), height / 2, -height / 2)
    p, n, t, uv = _lat_long(theta, offset, radius, segments)
    return (*_along(axis, p, n), t, uv)


def _ring(radius: float, z: float, segments: int):
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    return np.stack([radius * np.cos(phi), radius * np.sin(phi), np.full_like(phi, z)], 1), phi


def _cap(radius: float, z: float, up: bool, segments: int):
    ring, phi = _ring(radius, z, segments)
    p = np.vstack([[0.0, 0.0, z], ring])
    n = np.tile([0.0, 0.0, 1.0 if up else -1.0], (len(p), 1))
    j = np.arange(1, segments + 1)
    a, b = (j, j + 1) if up else (j + 1, j)            # CCW seen from the cap's side
    t = np.stack([np.zeros_like(j), a, b], 1)
    uv = np.vstack([[0.5, 0.5], 0.5 + 0.5 * np.stack([np.cos(phi), np.sin(phi)], 1)])
    return p, n, t, uv


def _side(r_bottom: float, r_top: float, height: float, segments: int):
    """Lateral surface from z=-h/2 (radius r_bottom) to z=+h/2 (radius r_top)."""
    bottom, phi = _ring(r_bottom, -height / 2, segments)
    top, _ = _ring(r_top, height / 2, segments)
    phi_top = phi
    if r_top == 0.0:      # cone apex: vertex j+1 closes segment j, normal at its mid-angle
        phi_top = phi - np.pi / segments
    slope = r_bottom - r_top

    def normal(angle):
        return np.stack([height * np.cos(angle), height * np.sin(angle),
                         np.full_like(angle, slope)], 1) / np.hypot(height, slope)
    p = np.vstack([top, bottom])                      # grid rows run top → bottom
    n = np.vstack([normal(phi_top), normal(phi)])
    uv = np.vstack([np.stack([phi / (2 * np.pi), np.ones_like(phi)], 1),
                    np.stack([phi / (2 * np.pi), np.zeros_like(phi)], 1)])
    tris = _grid(1, segments)
    if r_top == 0.0:
        tris = tris[len(tris) // 2:]                  # the other half collapses at the apex
    return p, n, tris, uv


def _merge(*parts):
    pts, nrm, tris, uvs, base = [], [], [], [], 0
    for p, n, t, uv in parts:
        pts.append(p), nrm.append(n), tris.append(t + base), uvs.append(uv)
        base += len(p)
    return np.vstack(pts), np.vstack(nrm), np.vstack(tris), np.vstack(uvs)


def cylinder(radius: float, height: float, axis: str = "Z", segments: int = SEGMENTS):
    p, n, t, uv = _merge(_side(radius, radius, height, segments),
                         _cap(radius, height / 2, True, segments),
                         _cap(radius, -height / 2, False, segments))
    return (*_along(axis, p, n), t, uv)


def cone(radius: float, height: float, axis: str = "Z", segments: int = SEGMENTS):
    """Base of ``radius`` at -height/2 along ``axis``, apex at +height/2."""
    p, n, t, uv = _merge(_side(radius, 0.0, height, segments),
                         _cap(radius, -height / 2, False, segments))
    return (*_along(axis, p, n), t, uv)


def cube(size: float):
    """Axis-aligned cube of edge ``size`` centred at the origin, 4 vertices per face."""
    e = np.eye(3)
    faces = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            u, v = e[(axis + 1) % 3], e[(axis + 2) % 3]     # u × v = +axis
            if sign < 0:
                u, v = v, u
            c = sign * e[axis]
            quad = (np.array([c - u - v, c + u - v, c + u + v, c - u + v])) * size / 2
            faces.append((quad, np.tile(c, (4, 1)), np.array([[0, 1, 2], [0, 2, 3]]),
                          np.array([[0.0, 0.0], [1, 0], [1, 1], [0, 1]])))
    return _merge(*faces)


def plane(width: float, length: float, axis: str = "Z"):
    """UsdGeom.Plane: normal +axis; width along X (along Z when axis is X), length along
    Y (along Z when axis is Y)."""
    e = np.eye(3)
    u, v = {"Z": (e[0] * width, e[1] * length), "Y": (e[2] * length, e[0] * width),
            "X": (e[1] * length, e[2] * width)}[axis]
    p = np.array([-u - v, u - v, u + v, -u + v]) / 2
    n = np.tile(np.cross(u, v) / np.linalg.norm(np.cross(u, v)), (4, 1))
    uv = np.array([[0.0, 0.0], [1, 0], [1, 1], [0, 1]])
    return p, n, np.array([[0, 1, 2], [0, 2, 3]]), uv
