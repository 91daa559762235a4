"""Compile small CasADi SX functions to C once and keep the shared objects on disk.

The OCP's block functions (one RK4 interval's Jacobian and Hessian, one disc pair, ...)
are evaluated hundreds of times per IPOPT iteration; compiled they run 3-8x faster
than CasADi's SX virtual machine. Only these small functions are compiled (seconds,
once per vehicle parameter set, cached in ``cache_dir()`` by a hash of the C source),
never the whole NLP (docs/design.md: that does not finish). Without a C compiler, or if
compiling fails, the SX functions are used as they are.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

from ompl_mamp import budget

_LOADED: dict[str, ca.Function] = {}
FLAGS = ("-O2", "-shared", "-fPIC")
#: One compile: its own shell renames the output in (atomic: concurrent builders never see half a
#: file) and removes its folder, so it needs nothing of the run that started it.
_COMPILE = (
    'cc=$1 dir=$2 c=$3 so=$4; shift 4; "$cc" "$@" -o "$dir/out.so" "$c" -lm && mv "$dir/out.so" "$so"; rm -rf "$dir"'
)


def cache_dir() -> Path:
    from statespaces.cache import cache_dir as user_cache

    return user_cache("casadi-jit")


def compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


#: id(function) -> (function, cache key): generating the C source to hash it costs ~2 ms per
#: function, and a decomposed run builds ~100 NLPs from the same dozen block functions.
_KEYS: dict[int, tuple[ca.Function, str]] = {}


def _source(f: ca.Function) -> str:
    cg = ca.CodeGenerator(f.name(), {"with_header": False})
    cg.add(f)
    return cg.dump()


def _keyed(f: ca.Function) -> tuple[str, str | None]:
    """(key, source): the source only when it was generated now (a function seen before: None)."""
    hit = _KEYS.get(id(f))
    if hit is not None and hit[0] is f:
        return hit[1], None
    src = _source(f)
    key = hashlib.sha1((src + " ".join(FLAGS)).encode()).hexdigest()[:20]
    _KEYS[id(f)] = (f, key)
    return key, src


def compile_all(funcs: list[ca.Function]) -> list[ca.Function]:
    """The compiled equivalents of ``funcs`` (same names and signatures); originals on failure."""
    cc = compiler()
    if cc is None:
        return list(funcs)
    out_dir = cache_dir()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError:
        return list(funcs)
    jobs, plan = [], []
    for f in funcs:
        budget.check()
        key, src = _keyed(f)
        so = out_dir / f"{f.name()}_{key}.so"
        plan.append((f, key, so))
        if key in _LOADED or so.exists():
            continue
        src = src or _source(f)
        tmpdir = Path(tempfile.mkdtemp(prefix="jit", dir=out_dir))
        c = tmpdir / f"{f.name()}.c"
        c.write_text(src)
        jobs.append(
            subprocess.Popen(
                ["sh", "-c", _COMPILE, "sh", cc, str(tmpdir), str(c), str(so), *FLAGS],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
    for proc in jobs:
        while proc.poll() is None:  # a first compile takes seconds: the run's deadline stops the wait, and
            budget.check()  # the compilers finish in the background (the next run loads them)
            time.sleep(0.02)
    result = []
    for f, key, so in plan:
        if key not in _LOADED:
            try:
                _LOADED[key] = ca.external(f.name(), str(so)) if so.exists() else f
            except RuntimeError:
                _LOADED[key] = f
        result.append(_LOADED[key])
    return result
