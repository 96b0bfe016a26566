"""Refraction of the light direction and dielectric Fresnel terms (numpy twins of
``glsl/include/optics.glsl``), vectorised over arrays. No GL here.

``refract_*`` take GLSL ``refract``'s η = n_incident / n_transmitted, the Fresnel functions
pbrt's reciprocal. Past the critical angle the k = 0 limit replaces GLSL's zero vector, so
R is continuous. Conventions and modes: docs/model.md § delegate/shading/optics.py.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class RefractionMode(IntEnum):
    """Values of the GLSL ``REFRACT_*`` defines; their names are the setting's values."""

    OFF = 0
    ENTER = 1
    PAPER = 2


REFRACTION_MODES = tuple(m.name.lower() for m in RefractionMode)


def mode_id(name: str) -> int:
    """``"off"|"enter"|"paper"`` → the integer the GLSL ``refract_light`` expects."""
    try:
        return int(RefractionMode[name.upper()])
    except KeyError:
        raise ValueError(f"unknown refraction mode {name!r} "
                         f"(known: {', '.join(REFRACTION_MODES)})") from None


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def _normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def refract_continuous(incident, n_f, eta):
    """Unit refracted direction of unit ``incident`` through a surface with normal
    ``n_f`` (dot(n_f, incident) ≤ 0) and ratio ``eta``; past the critical angle the
    k = 0 (grazing) solution instead of GLSL's zero vector."""
    eta = np.asarray(eta, float)[..., None]
    cos_i = _dot(n_f, incident)
    k = 1.0 - eta * eta * (1.0 - cos_i * cos_i)
    t = eta * incident - (eta * cos_i + np.sqrt(np.maximum(k, 0.0))) * n_f
    return _normalize(t)


def refraction_k(to_light, n, eta):
    """GLSL refract's k = 1 − η²(1 − (n·I)²) for I = −L (k < 0: total internal reflection)."""
    cos_i = np.sum(np.asarray(n, float) * np.asarray(to_light, float), axis=-1)
    return 1.0 - np.asarray(eta, float) ** 2 * (1.0 - cos_i * cos_i)


def refract_light(to_light, n, ior, mode) -> np.ndarray:
    """Lookup direction R (..., 3) for light direction ``to_light`` at normal ``n``.

    ``ior`` and ``mode`` (RefractionMode values) broadcast over the leading axes.
    """
    L = np.asarray(to_light, float)
    n = np.asarray(n, float)
    shape = np.broadcast_shapes(L.shape, n.shape)
    L, n = np.broadcast_to(L, shape), np.broadcast_to(n, shape)
    ior = np.broadcast_to(np.asarray(ior, float), shape[:-1])
    mode = np.broadcast_to(np.asarray(mode), shape[:-1])
    incident = -L
    n_f = np.where(_dot(incident, n) < 0.0, n, -n)
    eta = np.where(mode == RefractionMode.PAPER, ior, 1.0 / ior)
    r = -refract_continuous(incident, n_f, eta)
    return np.where((mode == RefractionMode.OFF)[..., None], L, r)


def _cos_transmitted_squared(cos_i, eta):
    """cos²θt = 1 − sin²θi / η² for η = n_t/n_i (≤ 0: total internal reflection)."""
    return 1.0 - (1.0 - cos_i * cos_i) / (eta * eta)


def fresnel_dielectric(cos_i, eta) -> np.ndarray:
    """Exact unpolarised Fresnel reflectance for |cos θi| = ``cos_i`` (sign ignored) and
    η = n_t/n_i (pbrt's FrDielectric); 1 under total internal reflection (and at exactly
    grazing incidence)."""
    cos_i = np.abs(np.asarray(cos_i, float))
    eta = np.asarray(eta, float)
    cos_t2 = _cos_transmitted_squared(cos_i, eta)
    tir = cos_t2 <= 0.0
    cos_t = np.sqrt(np.where(tir, 1.0, cos_t2))
    r_parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return np.where(tir, 1.0, 0.5 * (r_parallel ** 2 + r_perpendicular ** 2))


def schlick(cos_i, eta) -> np.ndarray:
    """Schlick's approximation F0 + (1−F0)(1−cos)^5, F0 = ((η−1)/(η+1))², η = n_t/n_i.
    For η < 1 (leaving the denser medium) it uses cos θt and returns 1 under TIR."""
    cos_i = np.abs(np.asarray(cos_i, float))
    eta = np.asarray(eta, float)
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    cos_t2 = _cos_transmitted_squared(cos_i, eta)
    leaving = eta < 1.0
    cos = np.where(leaving, np.sqrt(np.maximum(cos_t2, 0.0)), cos_i)
    f = f0 + (1.0 - f0) * (1.0 - cos) ** 5
    return np.where(leaving & (cos_t2 <= 0.0), 1.0, f)
