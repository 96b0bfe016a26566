"""hdJade: a Hydra-style USD render delegate for translucent materials.

Public API (imported lazily so ``import delegate`` stays cheap): ``render``,
``StageRenderer``, ``RenderSettings``, ``Frame``, ``write_exr``, ``read_exr``,
``Recorder``, ``RecordOptions``.
"""

__version__ = "0.1.0"

_EXPORTS = {
    "render": "delegate.api", "StageRenderer": "delegate.api",
    "RenderSettings": "delegate.settings", "Frame": "delegate.frame",
    "write_exr": "delegate.io.exr", "read_exr": "delegate.io.exr",
    "Recorder": "delegate.record", "RecordOptions": "delegate.record",
}


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'delegate' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(module), name)


# Spelled out (not ``[*_EXPORTS]``) so static tools see the public names.
__all__ = [
    "Frame",
    "RecordOptions",
    "Recorder",
    "RenderSettings",
    "StageRenderer",
    "__version__",
    "read_exr",
    "render",
    "write_exr",
]
