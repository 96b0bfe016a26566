"""A rendered frame: named float AOV arrays plus provenance metadata."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# AOV name → channel count. Colour AOVs are RGB(A); scalar AOVs one channel.
AOV_CHANNELS = {
    "color": 4, "direct": 3, "translucency": 3, "normal": 3,
    "depth": 1, "primId": 1, "thickness": 1,
}
DEFAULT_AOVS = ("color",)


@dataclass
class Frame:
    """``aovs[name]`` is a float32 array (H, W, C) with row 0 at the *top* of the image
    (float16 for the colour-like AOVs of a frame rendered for a half output, ``half=True``).
    ``color`` is premultiplied RGBA. ``metadata`` holds the EXR header provenance."""

    width: int
    height: int
    aovs: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.aovs[name]
