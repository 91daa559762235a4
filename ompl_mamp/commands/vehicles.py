"""`ompl-mamp vehicles [--json]`: the registered vehicle models, their parameters and body sizes."""

from __future__ import annotations

import argparse
import json
import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("vehicles", help="list the vehicle models (`vehicle:` of a scenario's agent)")
    p.add_argument("--json", action="store_true", help="every model with its parameters and bodies, as JSON")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ompl_mamp.api import DEFAULT_VEHICLE, vehicles

    models = vehicles()
    if args.json:
        json.dump({"default": DEFAULT_VEHICLE, "vehicles": models}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    for m in models:
        tag = " (default)" if m["name"] == DEFAULT_VEHICLE else ""
        print(f"{m['name']}{tag}: {m['description']}")
        print(
            f"  {m['overall_length']:.2f} m long, {m['width']:.2f} m wide, minimum turning radius "
            f"{m['min_turning_radius']:.2f} m; states {', '.join(m['states'])}"
        )
        print(
            "  bodies: "
            + "; ".join(
                f"{n} {b['length']:.2f} x {b['width']:.2f} m ({b['rear']:+.2f} to {b['front']:+.2f} m about its axle)"
                for n, b in m["bodies"].items()
            )
        )
        print("  parameters: " + ", ".join(f"{k} {v:g}" for k, v in m["parameters"].items()))
        print(f"  source: {m['source']}")
    return 0
