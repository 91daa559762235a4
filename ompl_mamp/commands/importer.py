"""`ompl-mamp import clcbs FILE_OR_DIR... --scale S --out DIR`: other planners' benchmark
instances as our scenarios plus a manifest, so `ompl-mamp bench --instances DIR` runs them."""

from __future__ import annotations

import argparse

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    from ompl_mamp.formats.clcbs import DEFAULT_SCALE

    p = subparsers.add_parser(
        "import",
        help="convert other planners' benchmark instances (CL-CBS)",
        description="Convert instances of another planner into scenario files and a "
        "manifest.json for `ompl-mamp bench --instances DIR`.",
    )
    formats = p.add_subparsers(dest="format", required=True, metavar="FORMAT")
    c = formats.add_parser(
        "clcbs",
        help="CL-CBS instances (map.dimensions, point obstacles, car start/goal poses)",
        description="Scale every length by S, place each truck with its body centre on the "
        "scaled car's body centre (the car's yaw), snap to the lattice, and drop "
        "(and count) the instances the truck cannot take.",
    )
    c.add_argument("inputs", nargs="+", metavar="FILE_OR_DIR", help="instance files or directories of them")
    c.add_argument(
        "--scale",
        type=float,
        default=DEFAULT_SCALE,
        metavar="S",
        help=f"length scale (default {DEFAULT_SCALE:g}: the 3 m car becomes ~ the truck's length)",
    )
    c.add_argument("--out", required=True, metavar="DIR", help="output directory (scenarios + manifest.json)")
    c.add_argument("--name", default=None, help="name of the instance set (default: the --out directory's name)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.formats.clcbs import import_set

    if not args.scale > 0:
        raise UserError(Problem("", "--scale", f"must be positive, got {args.scale:g}"))
    m = import_set(args.inputs, args.scale, args.out, args.name, progress=not args.quiet)
    r = m["rejected"]
    why = ", ".join(f"{r[k]} {k.replace('_', ' ')}" for k in ("map_border", "obstacle", "overlap") if r[k])
    print(
        f"wrote {m['count']} of {m['read']} instances to {args.out} (scale {args.scale:g}); rejected "
        f"{r['instances']}" + (f" (instances with a start or goal: {why}; reasons in manifest.json)" if why else "")
    )
    return 0 if m["count"] else 1
