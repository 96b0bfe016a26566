"""Translucent material presets and the helper that authors the recommended network.

Measured presets are Jensen, Marschner, Levoy & Hanrahan 2001 ("A Practical Model for
Subsurface Light Transport", table of reduced scattering σ_s′ and absorption σ_a in mm⁻¹,
η = 1.3). Each preset's ``diffuse_color`` is derived, not measured: the medium's own total
diffuse reflectance with the boundary the default mode assumes (index-matched, isotropic
scattering: Chandrasekhar's H-function, ``delegate/shading/medium.py``), so the value the
authoring helper writes agrees with the surface colour the renderer derives from σ.
``diffuse_reflectance`` keeps the dipole's R_d at a given η (Jensen eq. 5, F_dr by Egan &
Hilgeman's fit) for comparisons.

``jade`` is SYNTHETIC: jade has no published measurement; its values are chosen by eye
(green: red and blue absorbed more than green) and flagged ``synthetic=True``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..snapshot import TranslucentData

RGB = tuple[float, float, float]
JENSEN_2001 = "Jensen et al. 2001, measured"
JENSEN_IOR = 1.3


def diffuse_reflectance(sigma_s: RGB, sigma_a: RGB, ior: float = JENSEN_IOR) -> RGB:
    """Dipole total diffuse reflectance R_d per channel (dimensionless, in [0, 1))."""
    f_dr = -1.440 / ior ** 2 + 0.710 / ior + 0.668 + 0.0636 * ior
    a = (1.0 + f_dr) / (1.0 - f_dr)

    def r_d(s, k):
        albedo = s / (s + k) if s + k > 0 else 0.0
        root = math.sqrt(3.0 * (1.0 - albedo))
        return albedo / 2.0 * (1.0 + math.exp(-4.0 / 3.0 * a * root)) * math.exp(-root)
    return tuple(r_d(s, k) for s, k in zip(sigma_s, sigma_a))


@dataclass(frozen=True)
class TranslucentPreset:
    """σ_s′ (``sigma_s``) and σ_a per millimetre, η, and the surface albedo to pair."""
    sigma_s: RGB
    sigma_a: RGB
    ior: float = JENSEN_IOR
    source: str = JENSEN_2001
    synthetic: bool = False
    diffuse_color: RGB = field(default=None)  # None → derived R_d

    def __post_init__(self):
        if self.diffuse_color is None:
            from .medium import medium_albedo_cached
            object.__setattr__(self, "diffuse_color",
                               medium_albedo_cached(tuple(self.sigma_s), tuple(self.sigma_a)))

    def translucent_data(self, mm_per_unit: float) -> TranslucentData:
        return TranslucentData(self.sigma_s, self.sigma_a, self.ior, self.diffuse_color,
                               mm_per_unit)


PRESETS: dict[str, TranslucentPreset] = {
    "marble": TranslucentPreset((2.19, 2.62, 3.00), (0.0021, 0.0041, 0.0071)),
    "skin1": TranslucentPreset((0.74, 0.88, 1.01), (0.032, 0.17, 0.48)),
    "skin2": TranslucentPreset((1.09, 1.59, 1.79), (0.013, 0.070, 0.145)),
    "wholemilk": TranslucentPreset((2.55, 3.21, 3.77), (0.0011, 0.0024, 0.014)),
    "skimmilk": TranslucentPreset((0.70, 1.22, 1.90), (0.0014, 0.0025, 0.0142)),
    "ketchup": TranslucentPreset((0.18, 0.07, 0.03), (0.061, 0.97, 1.45)),
    "apple": TranslucentPreset((2.29, 2.39, 1.97), (0.0030, 0.0034, 0.046)),
    "potato": TranslucentPreset((0.68, 0.70, 0.55), (0.0024, 0.0090, 0.12)),
    "cream": TranslucentPreset((7.38, 5.47, 3.15), (0.0002, 0.0028, 0.0163)),
    "chicken1": TranslucentPreset((0.15, 0.21, 0.38), (0.015, 0.077, 0.19)),
    "chicken2": TranslucentPreset((0.19, 0.25, 0.32), (0.018, 0.088, 0.20)),
    # SYNTHETIC — not a measurement (see the module docstring).
    "jade": TranslucentPreset((0.90, 1.10, 1.00), (0.12, 0.015, 0.07),
                              source="synthetic, chosen by eye", synthetic=True),
}


def resolve_preset(preset_or_values) -> TranslucentPreset:
    """A preset name, a TranslucentPreset, a TranslucentData, or a dict of
    ``sigma_s``/``sigma_a``/``ior``/``diffuse_color`` (or the USD input names)."""
    if isinstance(preset_or_values, TranslucentPreset):
        return preset_or_values
    if isinstance(preset_or_values, str):
        try:
            return PRESETS[preset_or_values.lower()]
        except KeyError:
            raise ValueError(f"unknown translucent preset {preset_or_values!r} "
                             f"(known: {', '.join(PRESETS)})") from None
    if isinstance(preset_or_values, TranslucentData):
        v = preset_or_values
        return TranslucentPreset(v.sigma_s, v.sigma_a, v.ior, "values", False, v.diffuse_color)
    v = dict(preset_or_values)
    alias = {"sigmaS": "sigma_s", "sigmaA": "sigma_a", "diffuseColor": "diffuse_color"}
    v = {alias.get(k, k): val for k, val in v.items()}
    return TranslucentPreset(tuple(v["sigma_s"]), tuple(v["sigma_a"]), v.get("ior", JENSEN_IOR),
                             "values", False, v.get("diffuse_color"))
