"""`ompl-mamp generate`: random benchmark instances as in the paper, plus manifest.json."""

from __future__ import annotations

import argparse

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "generate",
        help="random benchmark instances (paper protocol)",
        description="Write DIR/<name>.yaml scenarios and DIR/manifest.json: lattice starts "
        "and goals at rest, no overlapping starts or goals, every agent solvable "
        "alone. Instance i depends only on (seed, agents, obstacles, i).",
    )
    p.add_argument("--agents", type=int, required=True, metavar="N", help="agents per instance")
    p.add_argument("--obstacles", action="store_true", help="random circles and rectangles (10-15 per 200x200 m)")
    p.add_argument("--count", type=int, required=True, metavar="K", help="number of instances")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="master seed (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--size", type=float, nargs="+", default=[200.0], metavar="M", help="map width [height] in m (default 200)"
    )
    p.add_argument(
        "--check-time-limit",
        type=float,
        default=10.0,
        metavar="S",
        help="seconds for each single-agent solvability check (default 10)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.bench.generate import GeneratorConfig, write_set

    problems = []
    if args.agents < 1:
        problems.append(Problem("", "--agents", f"must be at least 1, got {args.agents}"))
    if args.count < 1:
        problems.append(Problem("", "--count", f"must be at least 1, got {args.count}"))
    if len(args.size) > 2 or min(args.size) < 30:
        problems.append(
            Problem(
                "",
                "--size",
                f"expected WIDTH [HEIGHT] of at least 30 m each, got {args.size}",
                "the vehicle is about 22 m long; e.g. --size 200",
            )
        )
    if args.check_time_limit <= 0:
        problems.append(Problem("", "--check-time-limit", "must be positive"))
    if problems:
        raise UserError(problems)
    width = args.size[0]
    height = args.size[1] if len(args.size) == 2 else width
    cfg = GeneratorConfig(
        agents=args.agents,
        obstacles=args.obstacles,
        seed=args.seed,
        width=width,
        height=height,
        check_time_limit=args.check_time_limit,
    )
    try:
        manifest = write_set(cfg, args.count, args.out, progress=not args.quiet)
    except RuntimeError as err:
        raise UserError(
            Problem("", "", str(err), "use a larger --size, fewer --agents or a longer --check-time-limit")
        ) from None
    r = manifest["rejected"]
    print(
        f"wrote {args.count} instances of {manifest['name']} to {args.out} in {manifest['time_s']:.1f} s; "
        f"rejected draws: {r['geometry']} geometry, {r['unsolvable']} unsolvable, {r['timeout']} check timeouts, "
        f"{r['maps']} maps"
    )
    return 0
