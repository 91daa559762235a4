"""Nothing lost: `solve`, `hlut build`, `primitives build` and `bench` killed at random moments
leave only complete outputs (or none yet). One seeded round here; the slow variant is
``python scripts/kill_loop.py --iterations 20``."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "kill_loop.py"


def test_kill_at_random_moments_leaves_only_complete_files():
    spec = importlib.util.spec_from_file_location("kill_loop", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    failures = mod.run(iterations=1, seed=7, verbose=False)
    assert not failures, failures
