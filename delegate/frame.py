"""A rendered frame and the AOV registry (GL-free): one entry per AOV drives its forward
output, its supersample filter (GPU resolve and numpy twin), its channels and storage.

An AOV comes from a forward-pass attachment: its own (``value``: the GLSL vec4 a shaded
sample writes, from the light loop's ``LightTotals t``, normal ``n``, ``depth``, ``prim_id``)
or a channel of the packed ``aux`` attachment. ``glsl/include/forward_outputs.glsl`` and
``glsl/resolve.frag`` include the code :func:`forward_outputs_glsl` and
:func:`resolve_outputs_glsl` generate from the table; :func:`resolve_reference` is the
resolve's numpy twin. Filters: ``box`` (mean of the S×S samples), ``box_normalized``
(renormalised, 0 where nothing was drawn), ``nearest_depth`` (the nearest covered sample),
``first_sample`` (the top-left sample; ids are never averaged), ``coverage_mean`` (the mean
over the covered samples).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NO_PRIM = -1.0
FAR_DEPTH = 1.0
AUX = "aux"
# aux channels: thickness, window depth, prim id, coverage (1 where a surface was drawn)
AUX_THICKNESS, AUX_DEPTH, AUX_PRIM, AUX_COVERAGE = range(4)
AUX_VALUE = "vec4(t.thickness, depth, prim_id, 1.0)"


@dataclass(frozen=True)
class AovSpec:
    name: str
    channels: int           # channels in the Frame array and the EXR layer
    filter: str             # box | box_normalized | nearest_depth | first_sample | coverage_mean
    value: str = ""         # GLSL vec4 of its own attachment ("" = a channel of aux)
    always_float: bool = False   # stored as float32 even when the output is half

    @property
    def attachment(self) -> str:
        return self.name if self.value else AUX


AOVS: dict[str, AovSpec] = {s.name: s for s in (
    AovSpec("color", 4, "box", "vec4((t.direct + t.trans) * alpha, alpha)"),
    AovSpec("direct", 3, "box", "vec4(t.direct, 1.0)"),
    AovSpec("translucency", 3, "box", "vec4(t.trans, 1.0)"),
    AovSpec("normal", 3, "box_normalized", "vec4(n, 1.0)"),
    AovSpec("depth", 1, "nearest_depth", always_float=True),
    AovSpec("primId", 1, "first_sample", always_float=True),
    AovSpec("thickness", 1, "coverage_mean", always_float=True),
)}
AOV_CHANNELS = {name: spec.channels for name, spec in AOVS.items()}
DEFAULT_AOVS = ("color",)
# Forward-pass attachments in location order (colour is always location 0).
ATTACHMENTS = tuple([s.name for s in AOVS.values() if s.value] + [AUX])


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


def attachments_for(aovs) -> tuple[str, ...]:
    """Forward attachments the AOVs need, in location order; colour always."""
    wanted = {"color"} | {AOVS[a].attachment for a in aovs}
    return tuple(a for a in ATTACHMENTS if a in wanted)


def resolved_dtype(aov: str, half: bool) -> str:
    """moderngl dtype of a resolved AOV target: 'f2' for colour-like AOVs of a half output."""
    return "f2" if half and not AOVS[aov].always_float else "f4"


def resolved_components(aov: str) -> int:
    """Channels of the resolved texture (RGB AOVs live in RGBA: RGB float targets are
    not colour-renderable in core GL; readback asks for the AOV's own channels)."""
    return 4 if AOVS[aov].channels >= 3 else 1


def glsl_defines() -> dict[str, object]:
    """The aux layout and empty-pixel values as ``#define``s (forward and resolve shaders)."""
    return {"AUX_THICKNESS": AUX_THICKNESS, "AUX_DEPTH": AUX_DEPTH, "AUX_PRIM": AUX_PRIM,
            "AUX_COVERAGE": AUX_COVERAGE, "FAR_DEPTH": float(FAR_DEPTH),
            "NO_PRIM": float(NO_PRIM)}


def _glsl_type(spec: AovSpec) -> str:
    return "vec4" if spec.channels >= 3 else "float"


def forward_outputs_glsl() -> str:
    """Declarations and ``write_aovs(t, n, alpha, depth, prim_id, blended)`` of every
    attachment (colour at location 0, the others at LOC_<NAME> when requested)."""
    decl, body = [], []
    for name in ATTACHMENTS:
        value = AOVS[name].value if name != AUX else AUX_VALUE
        loc = "0" if name == "color" else f"LOC_{name.upper()}"
        guard = name != "color"
        decl += ([f"#ifdef {loc}"] if guard else []) + \
            [f"layout(location = {loc}) out vec4 out_{name};"] + (["#endif"] if guard else [])
        write = f"    out_{name} = {value};" if not guard else \
            f"    out_{name} = blended ? vec4(0.0) : {value};"
        body += ([f"#ifdef {loc}"] if guard else []) + [write] + (["#endif"] if guard else [])
    head = "void write_aovs(LightTotals t, vec3 n, float alpha, float depth, float prim_id, " \
           "bool blended) {"
    return "\n".join(decl + [head] + body + ["}"]) + "\n"


_FILTERS = {
    "box": "STORE(box_mean(u_{att}, top_left))",
    "box_normalized": "STORE(normalized(box_mean(u_{att}, top_left)))",
    "nearest_depth": "aux_nearest_depth(top_left)",
    "first_sample": "aux_first_prim(top_left)",
    "coverage_mean": "aux_coverage_mean(top_left)",
}


def resolve_inputs_glsl() -> str:
    """Samplers of the bound attachments (HAS_<NAME>; each on its UNIT_RESOLVE_<NAME>) and
    an output per requested AOV (LOC_<NAME>), for ``glsl/resolve.frag``."""
    lines = []
    for name in ATTACHMENTS:
        has = f"HAS_{name.upper()}"
        lines += [f"#ifdef {has}", (f"layout(binding = UNIT_RESOLVE_{name.upper()}) "
                                    f"uniform sampler2D u_{name};"), "#endif"]
    for spec in AOVS.values():
        loc = f"LOC_{spec.name.upper()}"
        lines += [f"#ifdef {loc}",
                  f"layout(location = {loc}) out {_glsl_type(spec)} r_{spec.name};", "#endif"]
    return "\n".join(lines) + "\n"


def resolve_outputs_glsl() -> str:
    """``resolve_aovs(top_left)``: each requested AOV through its filter."""
    lines = ["void resolve_aovs(ivec2 top_left) {"]
    for spec in AOVS.values():
        expr = _FILTERS[spec.filter].format(att=spec.attachment)
        if spec.name == "color":
            expr = "STORE(with_background(box_mean(u_color, top_left)))"
        lines += [f"#ifdef LOC_{spec.name.upper()}", f"    r_{spec.name} = {expr};", "#endif"]
    return "\n".join(lines + ["}"]) + "\n"


def resolve_reference(samples: dict, pixel_samples: int, aovs) -> dict[str, np.ndarray]:
    """Numpy twin of ``glsl/resolve.frag``: supersampled attachments (row 0 = top) →
    requested AOVs at image resolution, float32."""
    s = pixel_samples

    def blocks(a):
        h, w, c = a.shape
        return a.reshape(h // s, s, w // s, s, c)
    aux = blocks(samples[AUX]) if AUX in samples else None
    covered = aux[..., AUX_COVERAGE] > 0 if aux is not None else None
    out = {}
    for name in aovs:
        spec = AOVS[name]
        if spec.filter in ("box", "box_normalized"):
            arr = blocks(samples[spec.attachment]).mean(axis=(1, 3))[..., : spec.channels]
            if spec.filter == "box_normalized":
                norm = np.linalg.norm(arr, axis=2, keepdims=True)
                arr = np.where(norm > 0, arr / np.maximum(norm, 1e-12), 0.0)
            out[name] = arr
        elif spec.filter == "nearest_depth":
            depth = np.where(covered, aux[..., AUX_DEPTH], FAR_DEPTH)
            out[name] = depth.min(axis=(1, 3))[..., None]
        elif spec.filter == "first_sample":
            ids = np.where(covered, aux[..., AUX_PRIM], NO_PRIM)
            out[name] = ids[:, 0, :, 0][..., None]
        elif spec.filter == "coverage_mean":
            t = (aux[..., AUX_THICKNESS] * aux[..., AUX_COVERAGE]).sum(axis=(1, 3))
            out[name] = (t / np.maximum(aux[..., AUX_COVERAGE].sum(axis=(1, 3)), 1e-12))[..., None]
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in out.items()}
