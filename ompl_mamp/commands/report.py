"""`ompl-mamp report`: markdown tables (paper Tables I-IV) and PNG figures of a results DB."""

from __future__ import annotations

import argparse
from pathlib import Path

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report",
        help="tables and figures of a results database",
        description="Write DIR/report.md (Tables I-IV of the paper, a summary of all runs) "
        "and PNG figures (problems solved vs agents, cost/time box plots).",
    )
    p.add_argument("db", metavar="RESULTS_DB", help="database written by `ompl-mamp bench`")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sqlite3

    from ompl_mamp.bench.report import write_report

    from ompl_mamp.bench.db import check_db

    db = Path(args.db)
    if not db.exists():
        raise UserError(Problem(str(db), "", "file not found", "run `ompl-mamp bench ... --db FILE` first"))
    check_db(db)
    try:
        md = write_report(db, args.out)
    except sqlite3.DatabaseError as err:
        raise UserError(Problem(str(db), "", f"not an ompl-mamp results database ({err})")) from None
    print(f"wrote {md}")
    return 0
