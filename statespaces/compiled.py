"""The one model's functions as compiled C, for per-state callbacks (the OMPL propagator,
validity checker).

OMPL calls these once per state from C++, so numpy's per-operation overhead dominates
(~300 us for one numpy RK4 step of a 9-vector here, ~90 us for a CasADi Function call).
This module generates C from the *same* CasADi expressions (any ``VehicleModel``'s
``dynamics`` and ``body_poses``), compiles it once with the system C compiler into a cache directory
(``statespaces.cache.cache_dir()``), and calls it through ctypes (a few us).
Without a compiler it falls back to the CasADi Function: results never depend on the
toolchain beyond rounding.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path
from collections.abc import Callable

import numpy as np

from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, casadi_functions

StepFn = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, float]]


def _cache_dir() -> Path:
    from statespaces.cache import cache_dir

    return cache_dir("compiled")


class CompiledFunction:
    """A CasADi SX Function evaluated through generated C; call(*inputs) -> list of flat outputs.

    Not thread-safe: inputs and outputs live in buffers owned by the object."""

    def __init__(self, F):
        self.name = F.name()
        self._in = [np.zeros(F.nnz_in(i)) for i in range(F.n_in())]
        self._out = [np.zeros(F.nnz_out(i)) for i in range(F.n_out())]
        self._casadi = F
        self._fn = _load(F)
        if self._fn is not None:
            dp = ctypes.POINTER(ctypes.c_double)
            self._arg = (dp * max(F.sz_arg(), 1))(*(a.ctypes.data_as(dp) for a in self._in))
            self._res = (dp * max(F.sz_res(), 1))(*(a.ctypes.data_as(dp) for a in self._out))
            self._iw = (ctypes.c_longlong * max(F.sz_iw(), 1))()
            self._w = (ctypes.c_double * max(F.sz_w(), 1))()

    @property
    def compiled(self) -> bool:
        return self._fn is not None

    def __call__(self, *inputs) -> list[np.ndarray]:
        if self._fn is None:
            return [np.asarray(o, dtype=float).ravel(order="F") for o in _as_list(self._casadi(*inputs))]
        for buf, v in zip(self._in, inputs):
            buf[:] = v
        if self._fn(self._arg, self._res, self._iw, self._w, 0):
            raise RuntimeError(f"compiled function {self.name} failed")
        return [o.copy() for o in self._out]


def _as_list(out) -> list:
    return list(out) if isinstance(out, (list, tuple)) else [out]


def _load(F):
    """Compile F (once, cached by a hash of its serialisation) and return its C symbol, or None."""
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        return None
    import casadi as ca

    key = hashlib.sha256(F.serialize().encode()).hexdigest()[:16]
    name = f"{F.name()}_{key}"
    G = ca.Function(name, F.sx_in(), F.call(F.sx_in()))
    out = _cache_dir() / f"{name}.so"
    try:
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory() as tmp:
                gen = ca.CodeGenerator(f"{name}.c")
                gen.add(G)
                gen.generate(tmp + os.sep)
                so_tmp = Path(tmp) / f"{name}.so"
                subprocess.run(
                    [cc, "-O2", "-fPIC", "-shared", str(Path(tmp) / f"{name}.c"), "-o", str(so_tmp), "-lm"],
                    check=True,
                    capture_output=True,
                )
                # a move into place is atomic: no half-written library is ever loaded
                tmp_final = out.with_suffix(f".{os.getpid()}.tmp")
                shutil.move(str(so_tmp), tmp_final)
                os.replace(tmp_final, out)
        fn = getattr(ctypes.CDLL(str(out)), name)
        fn.restype = ctypes.c_int
        return fn
    except (OSError, subprocess.CalledProcessError, AttributeError):
        return None


@lru_cache(maxsize=8)
def compiled_step(p: VehicleModel = DEFAULT_PARAMS, substeps: int = 10) -> StepFn:
    """step(x, u, dt) -> (x_next, cost): ``substeps`` RK4 steps of ``p.rk4_step``."""
    _, F = casadi_functions(p, substeps)
    cf = CompiledFunction(F)

    def step(x: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        xn, c = cf(x, u, dt)
        return xn, float(c[0])

    step.compiled = cf.compiled  # type: ignore[attr-defined]
    return step


@lru_cache(maxsize=8)
def compiled_rollout(
    p: VehicleModel = DEFAULT_PARAMS, substeps: int = 10
) -> Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, float]]:
    """rollout(x, u, dt) -> (states after each of the ``substeps`` RK4 steps (substeps, nx), cost).

    The last row equals ``p.rk4_step(x, u, dt, substeps)[0]``; the others let a caller check
    bounds inside the interval."""
    import casadi as ca

    x = ca.SX.sym("x", p.nx)
    u = ca.SX.sym("u", p.nu)
    dt = ca.SX.sym("dt")
    xs, cost, xk = [], 0, x
    for _ in range(substeps):
        xk, c = p.rk4_step(xk, u, dt / substeps, 1)
        xs.append(xk)
        cost = cost + c
    F = ca.Function("rollout", [x, u, dt], [ca.horzcat(*xs), cost])
    cf = CompiledFunction(F)

    def rollout(state: np.ndarray, control: np.ndarray, h: float) -> tuple[np.ndarray, float]:
        X, c = cf(state, control, h)
        return X.reshape(substeps, p.nx), float(c[0])  # column-major (nx, substeps) = row-major (substeps, nx)

    rollout.compiled = cf.compiled  # type: ignore[attr-defined]
    return rollout


@lru_cache(maxsize=8)
def compiled_body_poses(p: VehicleModel = DEFAULT_PARAMS) -> Callable[[np.ndarray], np.ndarray]:
    """poses(x) -> (B, 3) array of (x, y, heading) of the model's bodies, rear to front
    (``VehicleModel.body_poses``; the 2-trailer: trailer, dolly, truck)."""
    import casadi as ca

    x = ca.SX.sym("x", p.nx)
    F = ca.Function("body_poses", [x], [ca.vertcat(*[c for pose in p.body_poses(x) for c in pose])])
    cf = CompiledFunction(F)
    n = len(p.body_names)
    return lambda state: cf(state)[0].reshape(n, 3)
