#!/usr/bin/env python
"""Convert whole CL-CBS benchmark sets into instance directories for `ompl-mamp bench`.

Each set ROOT/map<N>by<N>/agents<K>/<empty|obstacle> that exists becomes OUT/<N>-a<K>-<kind>
(via `ompl-mamp import clcbs`); a markdown table of read / converted / rejected instances per
set, with the reasons, is printed and written to OUT/rejections.md. For example

    python scripts/import_clcbs.py /work/shared/peers/CL-CBS/benchmark --out /tmp/clcbs \\
        --set map50by50 7 --set map100by100 3.5

CL-CBS's benchmark/ folder is in the public repository APRIL-ZJU/CL-CBS.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from ompl_mamp.formats.clcbs import import_set

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", help="CL-CBS's benchmark/ folder")
    ap.add_argument("--out", required=True, help="output folder (one sub-folder per set)")
    ap.add_argument(
        "--set",
        nargs=2,
        action="append",
        metavar=("MAP", "SCALE"),
        required=True,
        help="a map folder (e.g. map50by50) and the scale to import it at; repeatable",
    )
    args = ap.parse_args(argv)
    root, out = Path(args.root), Path(args.out)
    rows = [
        "| set | scale | read | converted | rejected | map border | obstacle | overlap | model overlap |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for map_name, scale in args.set:
        side = map_name.removeprefix("map").split("by")[0]
        agent_dirs = sorted((root / map_name).glob("agents*"), key=lambda p: int(p.name.removeprefix("agents")))
        for agents in agent_dirs:
            for kind in ("empty", "obstacle"):
                src = agents / kind
                if not src.is_dir():
                    continue
                name = f"{side}-a{agents.name.removeprefix('agents')}-{kind}"
                m = import_set([src], float(scale), out / name, name)
                r = m["rejected"]
                rows.append(
                    f"| {map_name}/{agents.name}/{kind} | {float(scale):g} | {m['read']} | {m['count']} | "
                    f"{r['instances']} | {r['map_border']} | {r['obstacle']} | {r['overlap']} | "
                    f"{r['model_overlap']} |"
                )
                print(rows[-1], flush=True)
    table = "\n".join(rows) + "\n"
    (out / "rejections.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
