"""`ompl-mamp primitives build|show`: generate the motion-primitive set, or print it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ompl_mamp.errors import Problem, UserError


def vehicle_name(name: str | None) -> str:
    """A registered vehicle model's name (None: the default); UserError listing them otherwise."""
    from ompl_mamp.api import DEFAULT_VEHICLE, VEHICLES

    if name is None:
        return DEFAULT_VEHICLE
    if name not in VEHICLES:
        raise UserError(
            Problem(
                "",
                "--vehicle",
                f"unknown vehicle {name!r}",
                f"registered vehicles: {', '.join(VEHICLES)} (`ompl-mamp vehicles`)",
            )
        )
    return name


def register(subparsers) -> None:
    p = subparsers.add_parser("primitives", help="build or show the motion-primitive set")
    sub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    b = sub.add_parser("build", help="optimise the time-synchronous primitives (CasADi + IPOPT)")
    b.add_argument(
        "--out", type=Path, default=None, help="output file (default: the shipped set, primitives/data/default.npz)"
    )
    b.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    b.add_argument("--seed", type=int, default=0, help="recorded in the file; the generator is deterministic")
    b.add_argument(
        "--vehicle",
        default=None,
        help="vehicle model (`ompl-mamp vehicles`; default the 2-trailer); "
        "the default output is then that model's shipped set",
    )
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--only", default=None, help=argparse.SUPPRESS)  # tests: maneuver indices "3,17" (plan_work order)
    b.set_defaults(func=_build)
    s = sub.add_parser("show", help="print the primitives (summary, or every primitive with --json)")
    s.add_argument("--file", type=Path, default=None, help="primitive-set file (default: the shipped set)")
    s.add_argument("--json", action="store_true", help="every primitive in world coordinates, as JSON")
    s.add_argument("--vehicle", default=None, help="the shipped set of this vehicle model (default the 2-trailer)")
    s.set_defaults(func=_show)


def _build(args: argparse.Namespace) -> int:
    from ompl_mamp.api import build_primitives

    if args.workers < 1:
        raise UserError(Problem("", "--workers", f"must be at least 1, got {args.workers}", "use --workers 2"))
    try:
        select = None if args.only is None else [int(i) for i in args.only.split(",")]
    except ValueError:
        raise UserError(
            Problem("", "--only", f"expected comma-separated maneuver indices, got {args.only!r}")
        ) from None
    rep = build_primitives(
        args.out,
        workers=args.workers,
        seed=args.seed,
        progress=not args.no_progress,
        select=select,
        vehicle=vehicle_name(args.vehicle),
    )
    print(
        f"wrote {rep['path']} ({rep['bytes'] / 1e6:.2f} MB): {rep['class_primitives']} class primitives, "
        f"fine_k={rep['fine_k']} (max disc displacement {rep['max_fine_displacement']:.3f} m)"
    )
    o = rep["ocp"]
    print(
        f"OCP solves {o['solves']}, not converged {o['failed']}, rejected after re-simulation {o['rejected']}; "
        f"maneuvers dropped {len(rep['dropped'])}" + (f": {', '.join(rep['dropped'])}" if rep["dropped"] else "")
    )
    print(f"time {rep['seconds_total']:.1f} s")
    return 0


def primitives_json(pset) -> dict:
    """The `primitives show --json` document (docs/design.md)."""
    lat = pset.lattice
    heads, vel, res = lat.headings, lat.velocities, lat.resolution
    out = []
    for p in pset.primitives:
        out.append(
            {
                "id": p.id,
                "kind": p.kind,
                "name": p.name,
                "start": [0.0, 0.0, float(heads[p.start_heading]), vel[p.start_v]],
                "end": [p.dx * res, p.dy * res, float(heads[p.end_heading]), vel[p.end_v]],
                "duration": p.n_steps * pset.t_s,
                "cost": p.cost,
                "t": [k * pset.t_s for k in range(p.n_steps + 1)],
                "x": p.x.tolist(),
                "u": p.u.tolist(),
            }
        )
    return {"t_s": pset.t_s, "lattice": lat.to_dict(), "primitives": out}


def _show(args: argparse.Namespace) -> int:
    from ompl_mamp.api import load_primitives

    pset = load_primitives(args.file, vehicle_name(args.vehicle))
    if args.json:
        json.dump(primitives_json(pset), sys.stdout)
        sys.stdout.write("\n")
        return 0
    lat = pset.lattice
    m = pset.meta
    print(
        f"{len(pset.primitives)} primitives (expanded by symmetry from {len(pset.class_primitives)} "
        f"class primitives), t_s = {pset.t_s} s, fine_k = {pset.fine_k}, generator {m.get('generator_version')}"
    )
    print(f"{'start (heading, v)':>20} {'count':>6} {'kinds'}")
    for c in lat.heading_classes():
        for iv, v in enumerate(lat.velocities):
            ps = pset.from_start(c, iv)
            kinds: dict[str, int] = {}
            for p in ps:
                kinds[p.kind] = kinds.get(p.kind, 0) + 1
            print(f"{f'({c}, {v:+g})':>20} {len(ps):>6} " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())))
    return 0
