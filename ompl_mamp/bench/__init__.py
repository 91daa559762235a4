"""Evaluation: instance generation, benchmark sweeps into an OMPL-style results database,
and the paper's tables and figures.

    generate.py   random instances (lattice starts/goals, optional obstacles), manifest
    planners.py   planner configurations ("cbs-lattice+improve", "single-sipp-ip", ...)
    db.py         the SQLite results database in the schema of ompl_benchmark_statistics
    worker.py     one run in one fresh process (python -m ompl_mamp.bench.worker)
    isolate.py    start that process, enforce the time limit, record crashes
    sweep.py      every (instance, planner) pair, local workers or Dask, resumable
    report.py     markdown tables (paper Tables I-IV) and PNG figures
"""
