"""Cube-map atlas geometry and order-2 real spherical harmonics (numpy twins of
``glsl/include/cube_faces.glsl`` and ``glsl/include/sh.glsl``). No GL here.

Cube faces in GL order +X, −X, +Y, −Y, +Z, −Z; one row band of six N×N faces per light;
nine SH coefficients per channel; irradiance after Ramamoorthi & Hanrahan 2001.
The atlas layout and the SH index order: docs/model.md § delegate/shading/sh.py.
"""

from __future__ import annotations

import numpy as np

FACE_COUNT = 6
SH_COEFFICIENT_COUNT = 9

# DESIGN §2.3 basis constants (dimensionless) and §2.4 irradiance constants
Y00 = 0.282095
Y1 = 0.488603
Y2_OFF = 1.092548   # Y2−2, Y2−1, Y21
Y20 = 0.315392
Y22 = 0.546274
C1, C2, C3, C4, C5 = 0.429043, 0.511664, 0.743125, 0.886227, 0.247708


def cube_face_direction(face, s, t) -> np.ndarray:
    """Unnormalised direction (..., 3) of point (s, t) on cube face ``face`` (GL order).

    ``face``, ``s`` and ``t`` broadcast against each other.
    """
    face, s, t = np.broadcast_arrays(np.asarray(face), np.asarray(s, float),
                                     np.asarray(t, float))
    one = np.ones_like(s)
    table = [
        (one, -t, -s),    # +X
        (-one, -t, s),    # −X
        (s, one, t),      # +Y
        (s, -one, -t),    # −Y
        (s, -t, one),     # +Z
        (-s, -t, -one),   # −Z
    ]
    out = np.zeros(s.shape + (3,))
    for f, (x, y, z) in enumerate(table):
        m = face == f
        out[m] = np.stack([x[m], y[m], z[m]], axis=-1)
    return out


def face_view_matrix(face: int) -> np.ndarray:
    """4×4 world→camera rotation (column vectors) for a camera at the origin that
    captures cube face ``face``: right = D(1,0)−D(0,0), up = −(D(0,1)−D(0,0)), looking
    down −Z at D(0,0). With a 90° perspective projection, NDC (x, y) of D(s, t) is
    (s, −t). Note det = −1 for every face (the GL cube convention is mirrored): the
    caller must flip its front-face winding (or disable culling) when drawing with it.
    For a capture point x_a: ``face_view_matrix(f) @ translation(−x_a)``.
    """
    d00 = cube_face_direction(face, 0.0, 0.0)
    right = cube_face_direction(face, 1.0, 0.0) - d00
    up = -(cube_face_direction(face, 0.0, 1.0) - d00)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, up, -d00
    return m


def texel_centres(n: int) -> np.ndarray:
    """Texel-centre coordinates (n,) in (−1, 1): (i + 0.5)/n·2 − 1."""
    return (np.arange(n) + 0.5) / n * 2.0 - 1.0


def _corner_solid_angle(x, y):
    return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))


def texel_solid_angles(n: int) -> np.ndarray:
    """Exact solid angle (sr) of every texel of an n×n face, shape (n, n) indexed
    [j, i] (row, column); symmetric, so the same table serves all faces. Sums to 4π/6."""
    h = 1.0 / n
    v, u = np.meshgrid(texel_centres(n), texel_centres(n), indexing="ij")
    a = _corner_solid_angle
    return a(u - h, v - h) - a(u - h, v + h) - a(u + h, v - h) + a(u + h, v + h)


def naive_texel_solid_angles(n: int) -> np.ndarray:
    """The common approximation (2/n)²·(1+u²+v²)^−1.5 (sr), for comparison only."""
    v, u = np.meshgrid(texel_centres(n), texel_centres(n), indexing="ij")
    return (2.0 / n) ** 2 * (1.0 + u * u + v * v) ** -1.5


def atlas_face_directions(n: int) -> np.ndarray:
    """Unit directions (6, n, n, 3) of the atlas texels, indexed [face, j, i]."""
    y, s = np.meshgrid(texel_centres(n), texel_centres(n), indexing="ij")
    d = np.stack([cube_face_direction(f, s, -y) for f in range(FACE_COUNT)])
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def sh_basis(dirs) -> np.ndarray:
    """The 9 real SH basis values (..., 9) at unit directions ``dirs`` (..., 3)."""
    d = np.asarray(dirs, float)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([
        np.full_like(x, Y00),
        Y1 * y, Y1 * z, Y1 * x,
        Y2_OFF * x * y, Y2_OFF * y * z,
        Y20 * (3.0 * z * z - 1.0),
        Y2_OFF * x * z,
        Y22 * (x * x - y * y),
    ], axis=-1)


def atlas_band(atlas: np.ndarray, n: int, light_index: int = 0) -> np.ndarray:
    """Radiance (6, n, n, 3) of one light's band of an atlas (N·L, 6N, C≥3), [face, j, i]."""
    band = np.asarray(atlas, float)[light_index * n:(light_index + 1) * n, :, :3]
    return band.reshape(n, FACE_COUNT, n, 3).transpose(1, 0, 2, 3)


def project_cubemap_atlas(atlas: np.ndarray, n: int, light_index: int = 0) -> np.ndarray:
    """SH coefficients (9, 3) of one light band: L_k = Σ radiance·Y_k(d)·Δω (float64)."""
    radiance = atlas_band(atlas, n, light_index)
    weights = sh_basis(atlas_face_directions(n)) * texel_solid_angles(n)[None, :, :, None]
    return np.einsum("fjik,fjic->kc", weights, radiance)


def sh_irradiance(coeffs, normals, order: int = 2) -> np.ndarray:
    """Irradiance (..., 3) at unit normals (..., 3) from coefficients (9, 3), per
    Ramamoorthi & Hanrahan eq. 13; ``order`` 1 uses only L00 and the L1m. Clamped ≥ 0."""
    L = np.asarray(coeffs, float)
    n = np.asarray(normals, float)
    x, y, z = (n[..., i, None] for i in range(3))
    e = C4 * L[0] + 2.0 * C2 * (L[3] * x + L[1] * y + L[2] * z)
    if order >= 2:
        e = e + (C1 * L[8] * (x * x - y * y) + C3 * L[6] * z * z - C5 * L[6]
                 + 2.0 * C1 * (L[4] * x * y + L[7] * x * z + L[5] * y * z))
    return np.maximum(e, 0.0)


def sh_radiance(coeffs, dirs) -> np.ndarray:
    """Band-limited radiance reconstruction Σ L_k Y_k(d), shape (..., 3)."""
    return sh_basis(dirs) @ np.asarray(coeffs, float)


def fibonacci_sphere(count: int) -> np.ndarray:
    """``count`` near-uniform unit directions (count, 3) (golden-angle spiral)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)
