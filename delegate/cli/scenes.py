"""``hdjade import MESH OUT.usda [--preset marble]`` and ``hdjade scenes [--out DIR]``."""

from __future__ import annotations

from pathlib import Path


def register(subparsers):
    imp = subparsers.add_parser("import", help="mesh file (PLY/OBJ/STL/…) → a USD scene with a "
                                "translucent material, main_cam and a light")
    imp.add_argument("mesh_file")
    imp.add_argument("usd_out")
    imp.add_argument("--preset", help="translucent preset: marble, skin1, skin2, wholemilk, "
                     "skimmilk, ketchup, apple, potato, cream, chicken1, chicken2, "
                     "jade (synthetic)")
    imp.add_argument("--meters-per-unit", type=float, default=0.01,
                     help="the mesh file's unit in metres (0.01 = cm)")
    imp.add_argument("--up-axis", default="Y", choices=("Y", "Z"))
    imp.set_defaults(func=_run_import)
    sc = subparsers.add_parser("scenes", help="regenerate the procedural scenes")
    sc.add_argument("--out", default="scenes", help="folder (default: scenes)")
    sc.set_defaults(func=_run_scenes)


def _run_import(args) -> int:
    from ..errors import SettingsError
    from ..usd.mesh_import import import_mesh
    try:
        path = import_mesh(args.mesh_file, args.usd_out, args.preset,
                           meters_per_unit=args.meters_per_unit, up_axis=args.up_axis)
    except ValueError as e:  # unknown preset
        raise SettingsError(f"--preset: {e}") from e
    print(f"{args.usd_out}: {path}")
    return 0


def _run_scenes(args) -> int:
    from ..scenes import write_all
    for path in write_all(Path(args.out)):
        print(path)
    return 0
