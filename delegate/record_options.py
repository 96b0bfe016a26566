"""The record options, defined once: every flag ``hdjade record`` takes (usdrecord's names)
and how a parsed command line becomes :class:`~delegate.record.RecordOptions`.

Who uses it: ``hdjade record`` (``cli/record.py``) and ``hdjade submit`` (``service/
commands.py`` builds its parser with :func:`add_record_options`; ``service/cli.py`` turns
the parsed flags into options with :func:`options_from_namespace`), so both commands
accept exactly the same options with the same help. The limits in the help text come from
``limits.py``, the ones the validator enforces.
"""

from __future__ import annotations

import argparse

from .errors import SettingsError
from .frame import AOVS
from .limits import MAX_FRAMES, image_side_range
from .record import RecordOptions
from .settings import parse_set_args

PURPOSES = ("default", "render", "proxy", "guide")     # UsdGeom's purpose tokens
COMPLEXITIES = ("low", "medium", "high", "veryhigh")


def add_record_options(p: argparse.ArgumentParser) -> None:
    """Every record option but the two paths (``record`` takes them as positionals,
    ``submit`` as FILE and ``--output``)."""
    p.add_argument("--sessionLayer", "-sl", help="a layer to use as the stage's session layer")
    p.add_argument("--mask", help="comma-separated prim paths to populate (stage mask)")
    _camera_args(p.add_argument_group("camera and image"))
    _time_args(p.add_argument_group("time"))
    _render_args(p.add_argument_group("rendering"))


def _camera_args(g) -> None:
    g.add_argument("--camera", "-cam", help="camera prim path or name (default: main_cam, "
                   "else a 50 mm camera framing the stage)")
    g.add_argument("--imageWidth", "-w", type=int,
                   help=f"image width (960), {image_side_range()}: frames beyond one render "
                   "target render in tiles, frames beyond 256 MiB stream to the file band by "
                   "band (16384² renders in < 1.5 GB); a frame that still needs more memory "
                   "than the machine has stops with the figure it would need")
    g.add_argument("--imageHeight", type=int, help="image height (default: camera aspect), "
                   f"{image_side_range()}")
    g.add_argument("--renderSettingsPrimPath", "-rs", help="UsdRender.Settings prim "
                   "(resolution, camera, products)")


def _time_args(g) -> None:
    g.add_argument("--frames", "-f", help="frame spec: 1:10, 1:10x2, 10:1, comma lists "
                   f"(at most {MAX_FRAMES:,} frames)")
    g.add_argument("--defaultTime", "-d", action="store_true",
                   help="render at USD's default time instead of the earliest time code")


def _render_args(g) -> None:
    g.add_argument("--purposes", default="proxy", help="purposes drawn besides 'default' "
                   f"(comma list of {', '.join(PURPOSES)}; default 'proxy', as usdrecord)")
    g.add_argument("--complexity", "-c", default="low", choices=COMPLEXITIES)
    g.add_argument("--disableCameraLight", action="store_true",
                   help="no headlight for stages without lights")
    g.add_argument("--aovs", default="color", help=f"comma list of AOVs: {', '.join(AOVS)}")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="render setting override, e.g. cubeFaceSize=32 (repeatable)")
    g.add_argument("--strict", action="store_true", help="fail (exit 1, no file written) on "
                   "bad prims and material values and on empty images instead of warning")


def parse_purposes(text: str) -> tuple[str, ...]:
    """``default`` plus the comma list, each one of UsdGeom's purposes."""
    extra = tuple(x.strip() for x in text.split(",") if x.strip())
    bad = [x for x in extra if x not in PURPOSES]
    if bad:
        raise SettingsError(f"--purposes: unknown purpose {bad[0]!r} (known: {', '.join(PURPOSES)})")
    return ("default",) + tuple(x for x in dict.fromkeys(extra) if x != "default")


def options_from_namespace(a: argparse.Namespace, usd_path: str,
                           output_pattern: str) -> RecordOptions:
    """Parsed record flags (as :func:`add_record_options` declares them) → RecordOptions."""
    settings = parse_set_args(a.set)
    if getattr(a, "strict", False):
        settings["strict"] = "1"
    return RecordOptions(
        usd_path=usd_path, output_pattern=output_pattern, camera=a.camera, frames=a.frames,
        default_time=a.defaultTime, width=a.imageWidth, height=a.imageHeight,
        purposes=parse_purposes(a.purposes), complexity=a.complexity,
        render_settings_prim=a.renderSettingsPrimPath,
        mask=tuple(m.strip() for m in (a.mask or "").split(",") if m.strip()),
        session_layer=a.sessionLayer, disable_camera_light=a.disableCameraLight,
        aovs=tuple(x.strip() for x in a.aovs.split(",") if x.strip()),
        settings=tuple(settings.items()))
