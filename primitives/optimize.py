"""The primitive OCP and Algorithm 1 of the paper (time-synchronous primitives).

optimizePrimitive: minimise the integral of l (``running_cost``) from a lattice state x0 to a
(possibly partly free) terminal state, subject to the kinematics and every state and control
bound, with free final time or with a fixed duration N * t_s. Transcription: multiple shooting
with one RK4 integrator (``rk4_step``, a few substeps) per interval; the fixed-duration problem
has one interval per t_s with the control held over it, so its controls reproduce the trajectory
under zero-order hold. Interval costs come from the same RK4 quadrature.

alpha and v1 are polynomials in time inside an interval (alpha'' = u_omega, v1'' = u_a held), so
their bounds are also imposed, exactly, at three interior points of every interval; the joint angles
(``joint_names``) get a 1 mrad safety margin so the bounds also hold between nodes.

Every problem shape (N, free time, end-position mode) is built once per process with start and
goal as parameters / variable bounds and reused (CasADi SX + nlpsol + IPOPT with MUMPS/AMD).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, rk4_step, simulate

#: RK4 substeps per shooting interval inside the OCP.
OCP_SUBSTEPS = 2
#: RK4 substeps per t_s when the stored samples are re-simulated.
STORE_SUBSTEPS = 10
#: Intervals of the free-final-time problem.
N_FREE = 40
BETA_MARGIN = 1e-3
T_MIN, T_MAX = 0.25, 200.0
#: Largest position deviation (m) between the optimiser's states and the ZOH re-simulation from x0
#: that is accepted (reverse driving is unstable, so errors grow along a primitive).
RESIM_TOL = 0.01

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.mumps_pivot_order": 0,
    "ipopt.max_iter": 400,
    "ipopt.tol": 1e-8,
}


@dataclass
class OCPResult:
    ok: bool
    status: str
    T: float
    x: np.ndarray  # (N+1, nx) optimiser states
    u: np.ndarray  # (N, 2)
    cost: float


@dataclass
class PrimitiveResult:
    """A verified time-synchronous primitive: states re-simulated from x0 under ZOH controls."""

    x: np.ndarray  # (n_steps + 1, nx)
    u: np.ndarray  # (n_steps, 2)
    cost: float
    n_steps: int
    resim_error: float  # largest position gap to the ZOH re-simulation from x0


class PrimitiveOCP:
    """Builds and caches the OCP shapes for one vehicle and sample time."""

    def __init__(self, params: VehicleModel = DEFAULT_PARAMS, t_s: float = 0.5, substeps: int = OCP_SUBSTEPS):
        self.p = params
        self.t_s = float(t_s)
        self.substeps = substeps
        self._solvers: dict[tuple, Any] = {}
        self.stats = {"solves": 0, "failures": 0}

    # -- building -------------------------------------------------------------
    def _solver(self, N: int, free_time: bool, line: bool):
        key = (N, free_time, line)
        if key in self._solvers:
            return self._solvers[key]
        import casadi as ca

        p = self.p
        NX, NU, IX = p.nx, p.nu, p.ix
        X = ca.SX.sym("X", NX, N + 1)
        U = ca.SX.sym("U", NU, N)
        T = ca.SX.sym("T") if free_time else None
        h = T / N if free_time else self.t_s
        nrm = ca.SX.sym("n", 3)  # end-position line: n0 x + n1 y = n2
        xs, us, hs = ca.SX.sym("xs", NX), ca.SX.sym("us", NU), ca.SX.sym("hs")
        xn, c = rk4_step(xs, us, hs, p, self.substeps)
        step = ca.Function("step", [xs, us, hs], [ca.vertcat(xn, c)])
        g, lbg, ubg = [], [], []
        J = 0
        ia, io, iv, ia1 = IX["alpha"], IX["omega"], IX["v1"], IX["a1"]
        for k in range(N):
            out = step(X[:, k], U[:, k], h)
            g.append(X[:, k + 1] - out[:NX])
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            J = J + out[NX]
            for s in (0.25, 0.5, 0.75):
                t = s * h
                g.append(X[ia, k] + X[io, k] * t + 0.5 * U[0, k] * t * t)
                g.append(X[iv, k] + X[ia1, k] * t + 0.5 * U[1, k] * t * t)
                lbg += [-p.alpha_max, -p.v_max]
                ubg += [p.alpha_max, p.v_max]
        if line:
            g.append(nrm[0] * X[0, N] + nrm[1] * X[1, N] - nrm[2])
            lbg.append(0.0)
            ubg.append(0.0)
        z = [ca.vec(X), ca.vec(U)] + ([T] if free_time else [])
        nlp = {"x": ca.vertcat(*z), "f": J, "g": ca.vertcat(*g), "p": nrm}
        solver = ca.nlpsol(f"prim_{N}_{int(free_time)}_{int(line)}", "ipopt", nlp, IPOPT_OPTIONS)
        self._solvers[key] = (solver, np.array(lbg), np.array(ubg))
        return self._solvers[key]

    # -- solving --------------------------------------------------------------
    def solve(
        self,
        x0: np.ndarray,
        xg: np.ndarray,
        *,
        N: int | None = None,
        end_pos: str = "fixed",
        line: tuple[float, float, float] | None = None,
        guess: OCPResult | None = None,
        T_guess: float | None = None,
        direction: int = 0,
    ) -> OCPResult:
        """optimizePrimitive. N=None: free final time on N_FREE intervals; else duration N * t_s.

        end_pos: "fixed" (end position = xg's), "free", or "line" (n0 x + n1 y = n2 with
        ``line``). The other end-state components are always xg's. direction +1 / -1 keeps
        v1 >= 0 / <= 0 throughout (no cusp inside a primitive).
        """
        free_time = N is None
        n = N_FREE if free_time else int(N)
        if n <= 0:
            raise ValueError("a primitive needs at least one interval")
        solver, lbg, ubg = self._solver(n, free_time, end_pos == "line")
        p = self.p
        NX, NU, IX = p.nx, p.nu, p.ix
        lo, hi = p.state_bounds()
        lo, hi = lo.copy(), hi.copy()
        for name in p.joint_names:
            lo[IX[name]] += BETA_MARGIN
            hi[IX[name]] -= BETA_MARGIN
        lbX = np.tile(lo[:, None], (1, n + 1))
        ubX = np.tile(hi[:, None], (1, n + 1))
        if direction > 0:
            lbX[IX["v1"]] = 0.0
        elif direction < 0:
            ubX[IX["v1"]] = 0.0
        lbX[:, 0] = ubX[:, 0] = x0
        lbX[2:, n] = ubX[2:, n] = xg[2:]
        if end_pos == "fixed":
            lbX[:2, n] = ubX[:2, n] = xg[:2]
        ulo, uhi = p.control_bounds()
        lbU = np.tile(ulo[:, None], (1, n))
        ubU = np.tile(uhi[:, None], (1, n))
        lbz = [lbX.ravel(order="F"), lbU.ravel(order="F")]
        ubz = [ubX.ravel(order="F"), ubU.ravel(order="F")]
        if free_time:
            lbz.append([T_MIN])
            ubz.append([T_MAX])
        X0, U0, T0 = self._initial_guess(x0, xg, n, guess, T_guess)
        z0 = [X0.ravel(order="F"), U0.ravel(order="F")] + ([[T0]] if free_time else [])
        par = np.array(line if line is not None else (0.0, 0.0, 0.0), dtype=float)
        sol = solver(x0=np.concatenate(z0), lbx=np.concatenate(lbz), ubx=np.concatenate(ubz), lbg=lbg, ubg=ubg, p=par)
        st = solver.stats()
        self.stats["solves"] += 1
        ok = bool(st.get("success", False))
        if not ok:
            self.stats["failures"] += 1
        z = np.asarray(sol["x"]).ravel()
        X = z[: NX * (n + 1)].reshape((NX, n + 1), order="F").T
        U = z[NX * (n + 1) : NX * (n + 1) + NU * n].reshape((NU, n), order="F").T
        T = float(z[-1]) if free_time else n * self.t_s
        return OCPResult(ok, str(st.get("return_status", "")), T, X, U, float(sol["f"]))

    def _initial_guess(self, x0, xg, n, guess, T_guess):
        NX, NU, IX = self.p.nx, self.p.nu, self.p.ix
        if guess is not None:
            s_old = np.linspace(0.0, 1.0, len(guess.x))
            s_new = np.linspace(0.0, 1.0, n + 1)
            X = np.column_stack([np.interp(s_new, s_old, guess.x[:, i]) for i in range(NX)])
            su_old = (np.arange(len(guess.u)) + 0.5) / len(guess.u)
            su_new = (np.arange(n) + 0.5) / n
            # time-scaled controls: derivatives scale with the duration ratio
            U = np.column_stack([np.interp(su_new, su_old, guess.u[:, i]) for i in range(NU)])
            T = guess.T if T_guess is None else T_guess
            r = guess.T / T if T > 0 else 1.0
            X[:, IX["omega"]] *= r
            X[:, IX["a1"]] *= r
            U *= r * r
            X[:, IX["v1"]] *= r
            X[0] = x0
            X[-1, 2:] = xg[2:]
            return X, U, T
        d = float(np.hypot(*(xg[:2] - x0[:2])))
        sign = 1.0 if np.dot(xg[:2] - x0[:2], [math.cos(x0[2]), math.sin(x0[2])]) >= 0 else -1.0
        if abs(x0[IX["v1"]]) > 0:
            sign = math.copysign(1.0, x0[IX["v1"]])
        elif abs(xg[IX["v1"]]) > 0:
            sign = math.copysign(1.0, xg[IX["v1"]])
        vmax, amax = self.p.v_max, self.p.a_max
        v0, vg = x0[IX["v1"]], xg[IX["v1"]]
        ramp = 1.2 * vmax / amax  # time to change speed by v_max under the jerk limit, roughly
        n_rest = int(v0 == 0) + int(vg == 0)
        if T_guess is None:
            T_guess = max(d / vmax + 0.5 * ramp * n_rest, 2.0 * math.sqrt(max(d, 0.1) / amax), self.t_s)
        T = T_guess
        s = np.linspace(0.0, 1.0, n + 1)
        X = np.zeros((n + 1, NX))
        X[:, 0] = x0[0] + s * (xg[0] - x0[0])
        X[:, 1] = x0[1] + s * (xg[1] - x0[1])
        X[:, 2] = x0[2] + s * (xg[2] - x0[2])
        t = s * T
        vc = sign * min(vmax, d / max(T - 0.5 * ramp * n_rest, 1e-3))
        up = np.clip(t / ramp, 0, 1) if v0 == 0 else np.ones_like(t)
        down = np.clip((T - t) / ramp, 0, 1) if vg == 0 else np.ones_like(t)
        X[:, IX["v1"]] = vc * np.minimum(up, down)
        return X, np.zeros((n, NU)), T

    # -- Algorithm 1 ----------------------------------------------------------
    def time_synchronous(
        self,
        x0: np.ndarray,
        xg: np.ndarray,
        guess: OCPResult | None = None,
        direction: int = 0,
        T_free: float | None = None,
    ) -> tuple[PrimitiveResult | None, dict[str, int]]:
        """Algorithm 1 for one terminal state: free-time solve, then durations floor/ceil(T/t_s).

        ``T_free``: the known free-time optimum (skips that solve). Returns the cheapest verified
        primitive (or None) and counts: solves, failed solves
        (IPOPT did not converge: infeasible durations below the free optimum included) and
        rejected (converged but the re-simulated ZOH trajectory missed the end or a bound).
        """
        counts = {"solves": 1, "failed": 0, "rejected": 0}
        if T_free is not None:
            # the free-time optimum is known (constant-speed cruise: l = 1 and T = d / v_max is the
            # least time); IPOPT would start from the interior and may stall on the active speed bound
            counts["solves"] = 0
            X, U, _ = self._initial_guess(x0, xg, N_FREE, None, T_free)
            free = OCPResult(True, "analytic", T_free, X, U, T_free)
        else:
            free = self.solve(x0, xg, guess=guess, direction=direction)
        if not free.ok:  # one retry from the generic initial guess, a bit slower
            counts["solves"] += 1
            counts["failed"] += 1
            T0 = None if guess is None else 1.3 * guess.T
            free = self.solve(x0, xg, direction=direction, T_guess=T0)
            if not free.ok:
                counts["failed"] += 1
                return None, counts
        q = free.T / self.t_s
        Ns = sorted({int(math.floor(q + 1e-9)), int(math.ceil(q - 1e-9))})
        best: PrimitiveResult | None = None
        for N in Ns:
            if N <= 0:
                continue
            counts["solves"] += 1
            r = self.solve(x0, xg, N=N, guess=free, T_guess=N * self.t_s, direction=direction)
            if not r.ok:
                counts["failed"] += 1
                continue
            prim = self.verify(x0, xg, r)
            if prim is None:
                counts["rejected"] += 1
                continue
            if best is None or prim.cost < best.cost:
                best = prim
        if best is None:  # fallback beyond Algorithm 1: the next longer durations
            for N in (Ns[-1] + 1, Ns[-1] + 2):
                counts["solves"] += 1
                r = self.solve(x0, xg, N=N, guess=free, T_guess=N * self.t_s, direction=direction)
                prim = self.verify(x0, xg, r) if r.ok else None
                if prim is None:
                    counts["failed" if not r.ok else "rejected"] += 1
                    continue
                best = prim
                break
        return best, counts

    def verify(self, x0: np.ndarray, xg: np.ndarray, r: OCPResult, end_pos: str = "fixed") -> PrimitiveResult | None:
        """Check an optimised fixed-duration trajectory; None when it does not hold up.

        The stored samples are the optimiser's states (they start and end exactly on the lattice
        states); they must match the ZOH re-simulation from x0 (``simulate``, fine RK4) within
        RESIM_TOL in position, and every sample must respect the bounds. The cost is the integral
        of l re-computed interval by interval from the stored samples with fine RK4.
        """
        ulo, uhi = self.p.control_bounds()
        u = np.clip(r.u, ulo, uhi)
        x = r.x.copy()
        x[0] = x0
        if end_pos == "fixed":
            x[-1] = xg
        else:
            x[-1, 2:] = xg[2:]
        xs, _ = simulate(x0, u, self.t_s, self.p, STORE_SUBSTEPS)
        err = float(np.abs(xs[:, :2] - x[:, :2]).max())
        lo, hi = self.p.state_bounds()
        if err > RESIM_TOL or np.any(x < lo - 1e-6) or np.any(x > hi + 1e-6):
            return None
        _, costs = rk4_step(x[:-1], u, self.t_s, self.p, STORE_SUBSTEPS)
        return PrimitiveResult(x, u, float(np.sum(costs)), len(u), err)
