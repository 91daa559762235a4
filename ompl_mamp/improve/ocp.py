"""The multi-phase OCP: transcription (multiple shooting, RK4, ZOH), constraints, solve.

Decision variables: per agent its states at every global node up to its arrival node and
its controls on every interval before it; one free duration T_m per phase. All agents
still moving in phase m share its grid T_m / N_m, so a collision constraint pairs two
states at the same time; an agent that has arrived is represented by its (fixed) final
node, so it stays an obstacle. Continuity across phases is structural (the last node of
phase m is the first of m + 1). Start and goal states are fixed through lbx = ubx, the
map size enters through lbg/ubg and obstacle geometry through the parameter vector, so
one built solver serves every instance of the same shape (``Shape`` is the cache key).

Constraints, each a small block (``blocks.py``):
- dynamics: x_{k+1} = RK4(x_k, u_k, T_m / N_m) with ``substeps`` steps; cost = RK4 quadrature of l;
- agent pairs: |c_a - c_b|^2 >= (r_a + r_b + margin)^2 for covering discs a, b of two agents, or
  per (node, body pair) the exact body rectangles: a separating line n . x = c (|n| <= 1, three
  variables per row) with the 4 corners of one body >= rect_margin / 2 on one side and the other's
  on the other (``pair_rows``: where the warm start violates the disc rows, by default, since step
  1 checks trucks on the exact bodies); ``mesh.rect_dips`` refines phases where they touch between nodes;
- circles: |c_a - o|^2 >= (r_a + R + margin)^2;
- convex polygons: separating unit vector n per (disc, piece, node), see ``shapes.py``;
- border: every body corner in [margin, W - margin] x [margin, H - margin] (exact for rectangles);
- hull: alpha and v1 are exact quadratics of time on an interval (alpha'' = u_omega,
  v1'' = u_a), so with the node bounds, bounding the middle Bezier control point
  x_k + x'_k h / 2 keeps them inside their bounds *between* the nodes too.
Pair/obstacle/border rows are prefiltered: only (node, disc, other) whose warm start comes
within ``pair_prefilter`` / ``prefilter`` metres (agent pairs also across ``pair_window_s``
of re-timing); the solution is then checked at every node and missing rows
are added and the problem re-solved (``joint.py``, ``sweeps.py``).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ompl_mamp.improve.blocks import BlockNLP, BlockType
from ompl_mamp.improve.phases import PhasePlan
from statespaces import geometry
from statespaces.tractor_trailer import NU, NX, VehicleParams, rk4_step

BIG = 1e20


@dataclass(frozen=True)
class OcpConfig:
    """Transcription and solver settings (all in SI units)."""

    # s per interval, from the step-1 phase durations: 1 s, not step 1's 0.5 s sample time, halves the NLP
    # (IPOPT's CPU -33..42 %, cost +0.04 %: docs/results/step2.md); mesh.py refines where RK4 is not exact
    dt_target: float = 1.0
    max_intervals: int = 400  # cap on the total number of intervals (longer intervals beyond)
    min_intervals: int = 2  # per phase
    substeps: int = 1  # RK4 steps per interval (the output is re-simulated with the same)
    pair_margin: float = 0.15  # m added to r_a + r_b: covers the dip between nodes
    # agent pairs: 'discs' (covering disc pairs), 'bodies' (the exact body rectangles, a separating line
    # each), 'auto' (rectangles per node and body pair where the warm start violates the disc rows: a
    # step-1 plan checked on the exact bodies may pass closer than the discs allow)
    pair_rows: str = "auto"
    rect_margin: float = (
        0.3  # m: the gap of two exact bodies at the nodes (a corner dips more between them than a disc)
    )
    obstacle_margin: float = 0.1
    border_margin: float = 0.02
    prefilter: float = 3.0  # m: disc gap to obstacles / border below which a row is built
    pair_prefilter: float = 1.0  # m: the same for two agents' discs (these rows dominate the NLP's size)
    pair_window_s: float = 10.0  # s: agent pairs also compare states this far apart in time
    retime_share: float = 0.15  # obstacles: rows from the path within pair_window_s + this share of t (rows.py)
    bound_shrink: float = 0.995  # node bounds of the joint angles (nonlinear between nodes; the rest is exact)
    max_interval_s: float = 1.0  # cap on T_m / N_m; a phase at its cap gets more intervals (mesh.py)
    integration_tol: float = 2e-4  # largest gap of an interval to a fine integration (validate allows 1e-3)
    min_cap_gain: float = 0.0  # a phase at its duration cap is refined only if relaxing it gains more
    cap_growth: float = 1.5  # ... and then gets this many times its intervals
    max_rounds: int = 6  # solve, add missing rows / refine the mesh, re-solve
    tol: float = 1e-6
    max_iter: int = 1000
    mu_strategy: str = "adaptive"
    # a warm start is near the optimum: a small barrier parameter, and never raised above it (IPOPT's
    # adaptive strategy otherwise pushes it to ~5 and walks far away from the warm start first)
    mu_init: float = 1e-2
    mu_max: float = 1e-2
    print_level: int = 0
    ipopt: tuple = ()  # extra IPOPT options as (name, value) pairs
    jit: bool = True  # compile the block functions to C (cached on disk; SX VM without a compiler)
    anytime_tol: float = 1e-4  # an IPOPT iterate this feasible is an anytime candidate (then validated)
    stop_after: int | None = None  # stop IPOPT after this many iterations in all, as a deadline would
    # IPOPT options of a round that starts from the last round's primal and dual solution
    warm_ipopt: tuple = (
        ("warm_start_init_point", "yes"),
        ("mu_init", 1e-4),
        ("warm_start_bound_push", 1e-6),
        ("warm_start_mult_bound_push", 1e-6),
        ("warm_start_slack_bound_push", 1e-6),
    )
    method: str = "auto"  # 'joint' (one NLP), 'sweeps' (Gauss-Seidel), 'hybrid' (sweeps, then joint), 'auto'
    max_sweeps: int = 4  # Gauss-Seidel sweeps over all agents at most
    sweep_tol: float = 0.002  # stop when a sweep gains less than this share of the cost
    max_agent_solves: int = 8  # fixed-time solves per agent and sweep (the arrival-time search)
    # an arrival whose solve failed is not solved again in later sweeps: off, since a blocker that moves
    # makes it feasible (5 plans of 10 trucks, sweeps only: 11.7 % with it and a cap of 2 failed solves
    # per search, 13.6 % with neither; docs/results/step2.md)
    remember_failed: bool = False
    agent_max_iter: int = 60  # IPOPT iterations of one such solve (more: too fast to be feasible, in practice)
    agent_give_up: tuple = (25, 0.05)  # ... and stop it when after 25 iterations it is still 0.05 infeasible
    warm_repair: str = "blend"  # a solution through a missing row: 'blend' back to the last clear mix, 'restart'
    # the joint NLP of 'hybrid' (from the sweeps' plan, 10 trucks: 5 rounds, 4 of them refinements that
    # restart IPOPT): joint angles 2 % inside their bounds at the nodes, so they stay inside between
    # them without a refinement, and no refinement for a duration cap worth less than 0.5 (cost units);
    # a cap worth relaxing gets 3x its intervals at once, not 1.5x (fewer restarts; the measured setting)
    hybrid_joint: tuple = (("bound_shrink", 0.98), ("min_cap_gain", 0.5), ("cap_growth", 3.0))


@dataclass(frozen=True)
class Shape:
    """Everything that fixes the NLP's structure (the cache key)."""

    intervals: tuple[int, ...]
    params: VehicleParams
    substeps: int
    margins: tuple[float, float, float]
    pairs: bytes  # (R, 5) int rows: node, i, j, disc a, disc b (i, j in phase order)
    circles: bytes  # (R, 4): node, i, disc a, circle c   (c indexes the circle list)
    polys: tuple[tuple[int, bytes], ...]  # per vertex count V: (R, 4): node, i, disc a, piece k
    border: bytes  # (R, 3): node, i, corner q (corner q % 4 of body q // 4)
    n_circles: int
    piece_sizes: tuple[int, ...]
    rects: bytes = b""  # (R, 5): node, i, j, body a, body b (exact rectangles, a separating line each)
    rect_margin: float = 0.0


def rows(a: bytes, width: int) -> np.ndarray:
    return np.frombuffer(a, dtype=np.int64).reshape(-1, width)


def pack(a) -> bytes:
    return np.ascontiguousarray(np.asarray(a, dtype=np.int64)).tobytes()


@dataclass
class Layout:
    """Indices of the decision variables in w."""

    plan: PhasePlan
    x0: np.ndarray  # (M,) start of each agent's state block
    u0: np.ndarray
    t0: int
    n0: int  # first separating-normal variable
    nw: int = 0
    s0: int = 0  # first separating-line variable (nx, ny, c) of the rectangle pair rows
    nx: int = NX  # the vehicle model's state and control sizes
    nu: int = NU

    @classmethod
    def create(cls, plan: PhasePlan, n_normals: int, nx: int = NX, nu: int = NU, n_lines: int = 0) -> Layout:
        last = plan.node_offsets[1:]
        xs, us, off = [], [], 0
        for K in last:
            xs.append(off)
            off += nx * (int(K) + 1)
        for K in last:
            us.append(off)
            off += nu * int(K)
        t0 = off
        off += plan.n_phases
        lay = cls(plan, np.array(xs), np.array(us), t0, off, nx=nx, nu=nu)
        lay.s0 = off + 2 * n_normals
        lay.nw = lay.s0 + 3 * n_lines
        return lay

    def x(self, i: int, node) -> np.ndarray:
        """Indices (..., nx) of agent i's state at global node(s) (parked agents: their arrival node)."""
        node = np.minimum(np.asarray(node), self.plan.last_node(i))
        return self.x0[i] + self.nx * node[..., None] + np.arange(self.nx)

    def u(self, i: int, k) -> np.ndarray:
        return self.u0[i] + self.nu * np.asarray(k)[..., None] + np.arange(self.nu)


# -- block types (built once per vehicle and substeps) -----------------------------------
_BLOCKS: dict = {}


def _onehot_center(x, d, p: VehicleParams):
    cen = geometry.disc_cover(p).centers(x, p)
    cx = sum(d[k] * c[0] for k, c in enumerate(cen))
    cy = sum(d[k] * c[1] for k, c in enumerate(cen))
    return cx, cy


def _onehot_corner(x, d, p: VehicleParams):
    """The body corner picked by the one-hot ``d`` (4 per body, as ``geometry.rectangle_corners``)."""
    cx = cy = 0
    for b, ((bx, by, th), rect) in enumerate(zip(geometry.body_poses(x, p), geometry.body_rectangles(p))):
        c, s = ca.cos(th), ca.sin(th)
        for k, (lx, ly) in enumerate(
            (
                (rect.rear, -rect.width / 2),
                (rect.front, -rect.width / 2),
                (rect.front, rect.width / 2),
                (rect.rear, rect.width / 2),
            )
        ):
            cx = cx + d[4 * b + k] * (bx + c * lx - s * ly)
            cy = cy + d[4 * b + k] * (by + s * lx + c * ly)
    return cx, cy


def _onehot_body_corners(x, d, p: VehicleParams) -> list[tuple]:
    """The 4 corners of the body picked by the one-hot ``d`` (one entry per body)."""
    out = []
    for k in range(4):
        sel = np.zeros(4)
        sel[k] = 1.0
        out.append(_onehot_corner(x, [d[b] * sel[q] for b in range(len(p.body_rectangles())) for q in range(4)], p))
    return out


def block_types(p: VehicleParams, substeps: int) -> dict[str, BlockType]:
    key = (p, substeps)
    if key in _BLOCKS:
        return _BLOCKS[key]
    D = geometry.disc_cover(p).count
    NX, NU = p.nx, p.nu

    def dyn(z, q, d):
        x, u, xn, T = z[:NX], z[NX : NX + NU], z[NX + NU : 2 * NX + NU], z[2 * NX + NU]
        x1, c = rk4_step(x, u, T * d[0], p, substeps)
        return x1 - xn, c

    def pair(z, q, d):
        ax, ay = _onehot_center(z[:NX], d[:D], p)
        bx, by = _onehot_center(z[NX:], d[D : 2 * D], p)
        return (ax - bx) ** 2 + (ay - by) ** 2 - d[2 * D] ** 2, None

    def circle(z, q, d):
        ax, ay = _onehot_center(z, d[:D], p)
        return (ax - q[0]) ** 2 + (ay - q[1]) ** 2 - (q[2] + d[D]) ** 2, None

    def border(z, q, d):
        return ca.vertcat(*_onehot_corner(z, d, p)), None

    def rect(z, q, d):  # z: both states, then the line (nx, ny, c); d: one-hot bodies, half the margin
        B = len(p.body_rectangles())
        nx_, ny_, c = z[2 * NX], z[2 * NX + 1], z[2 * NX + 2]
        g = [nx_ * ax + ny_ * ay - c - d[2 * B] for ax, ay in _onehot_body_corners(z[:NX], d[:B], p)]
        g += [c - nx_ * bx - ny_ * by - d[2 * B] for bx, by in _onehot_body_corners(z[NX : 2 * NX], d[B : 2 * B], p)]
        g.append(1 - nx_**2 - ny_**2)
        return ca.vertcat(*g), None

    def hull(z, q, d):  # z: alpha, omega, v1, a1 at node k and T of its phase; d: 1 / N_m
        half = 0.5 * z[4] * d[0]
        return ca.vertcat(z[0] + z[1] * half, z[2] + z[3] * half), None

    out = {
        "dyn": BlockType.create("dyn", 2 * NX + NU + 1, 0, 1, dyn),
        "pair": BlockType.create("pair", 2 * NX, 0, 2 * D + 1, pair),
        "circle": BlockType.create("circle", NX, 3, D + 1, circle),
        "border": BlockType.create("border", NX, 0, 4 * len(p.body_rectangles()), border),
        "hull": BlockType.create("hull", 5, 0, 1, hull),
        "rect": BlockType.create("rect", 2 * NX + 3, 0, 2 * len(p.body_rectangles()) + 1, rect),
    }
    _BLOCKS[key] = out
    return out


def poly_block(p: VehicleParams, nv: int) -> BlockType:
    key = (p, "poly", nv)
    if key not in _BLOCKS:
        D = geometry.disc_cover(p).count
        NX = p.nx

        def poly(z, q, d):
            ax, ay = _onehot_center(z[:NX], d[:D], p)
            nx_, ny_ = z[NX], z[NX + 1]
            g = [nx_ * (q[2 * j] - ax) + ny_ * (q[2 * j + 1] - ay) - d[D] for j in range(nv)]
            g.append(1 - nx_**2 - ny_**2)
            return ca.vertcat(*g), None

        _BLOCKS[key] = BlockType.create(f"poly{nv}", NX + 2, 2 * nv, D + 1, poly)
    return _BLOCKS[key]


class Monitor(ca.Callback):
    """IPOPT iteration callback: stops the solve at ``deadline`` (perf_counter), after
    ``stop_after`` iterations or when the run budget (ompl_mamp.budget: memory limit, the run's
    deadline; ``stopped_by`` keeps its exception) is exceeded, reports the iteration count as
    progress, and keeps the ``keep`` cheapest iterates that are feasible to ``feasible_tol``
    (bounds of x and g), the anytime candidates.

    Options of a built nlpsol are fixed, so the per-solve settings live here (``arm``)."""

    def __init__(self, nx: int, ng: int, npar: int):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.npar = nx, ng, npar
        self.arm(float("inf"))
        self.construct("monitor", {})

    def arm(
        self,
        deadline: float,
        bounds=None,
        feasible_tol: float = 0.0,
        stop_after: int | None = None,
        keep: int = 3,
        below: float = float("inf"),
        give_up: tuple[int, float] | None = None,
    ) -> None:
        """Before a solve: its deadline and, for the candidates, (lbx, ubx, lbg, ubg), the
        feasibility tolerance and an objective they must beat (``below``, e.g. step 1's cost).
        ``give_up`` (k, v): stop when after k iterations the constraint violation is still above v
        (``gave_up`` is then set): a problem that far from feasible is, in practice, infeasible."""
        self.deadline, self.bounds, self.feasible_tol = float(deadline), bounds, float(feasible_tol)
        self.stop_after, self.keep, self.below = stop_after, int(keep), float(below)
        self.give_up, self.gave_up = give_up, False
        self.iterations = 0
        self.stopped_by: Exception | None = None  # the run budget's exception, when it stopped the solve
        self.best: list[tuple[float, np.ndarray]] = []  # (objective, x), cheapest first

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        from ompl_mamp import budget

        self.iterations += 1
        budget.progress(iterations=self.iterations)
        try:
            budget.check()
        except budget.BudgetExceeded as err:
            self.stopped_by = err
            return [1]
        if self.bounds is not None and self.keep:
            self._consider(float(arg[1]), np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel())
        if self.bounds is not None and self.give_up and self.iterations == self.give_up[0]:
            self.gave_up = self._violation(np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel()) > self.give_up[1]
        stop = (
            self.gave_up
            or time.perf_counter() > self.deadline
            or (self.stop_after is not None and self.iterations >= self.stop_after)
        )
        return [1 if stop else 0]

    def _violation(self, x: np.ndarray, g: np.ndarray) -> float:
        lbx, ubx, lbg, ubg = self.bounds
        return max(
            float(np.max(lbx - x, initial=0.0)),
            float(np.max(x - ubx, initial=0.0)),
            float(np.max(lbg - g, initial=0.0)),
            float(np.max(g - ubg, initial=0.0)),
        )

    def _consider(self, f: float, x: np.ndarray, g: np.ndarray) -> None:
        if not f < self.below or (len(self.best) >= self.keep and f >= self.best[-1][0]):
            return
        if self._violation(x, g) <= self.feasible_tol:
            self.best = sorted(self.best + [(f, x.copy())], key=lambda c: c[0])[: self.keep]


# -- the built problem ---------------------------------------------------------------
@dataclass
class BuiltOcp:
    shape: Shape
    layout: Layout
    solver: ca.Function
    ng: int
    border_rows: slice
    border_radius: np.ndarray  # per border row pair: the border margin
    poly_normal_idx: list  # per poly group: (R, 2) variable indices of n
    build_s: float
    monitor: Monitor
    hull_rows: slice = field(default_factory=lambda: slice(0, 0))  # pairs (alpha, v1) per interval
    p_circles: slice = field(default_factory=lambda: slice(0, 0))
    p_polys: list = field(default_factory=list)  # per piece: slice into p
    row_groups: list = field(default_factory=list)  # (kind, rows (R, w), first g row, g rows per row)
    rect_line_idx: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))  # (R, 3): nx, ny, c

    def duals(self, lam_g: np.ndarray) -> dict:
        """Multipliers keyed by row: 'fixed' (dynamics and hull rows, same for the same grid) and
        (kind, row tuple) for every collision row."""
        out = {"fixed": lam_g[: self.hull_rows.stop].copy()}
        for kind, r, first, per in self.row_groups:
            vals = lam_g[first : first + per * len(r)].reshape(len(r), per)
            out.update(zip(((kind, tuple(row)) for row in r.tolist()), vals))
        return out

    def lam_g0(self, duals: dict) -> np.ndarray:
        """Initial multipliers from ``duals`` of a solve on the same grid (new rows start at 0)."""
        lam = np.zeros(self.ng)
        fixed = duals.get("fixed")
        if fixed is not None and len(fixed) == self.hull_rows.stop:
            lam[: len(fixed)] = fixed
        for kind, r, first, per in self.row_groups:
            for k, row in enumerate(r.tolist()):
                v = duals.get((kind, tuple(row)))
                if v is not None:
                    lam[first + per * k : first + per * (k + 1)] = v
        return lam


_CACHE: OrderedDict[tuple, BuiltOcp] = OrderedDict()
CACHE_SIZE = 8


def cache_key(shape: Shape, cfg: OcpConfig) -> tuple:
    """A built solver is reused for the same shape and the same solver options."""
    return (shape, cfg.tol, cfg.max_iter, cfg.mu_strategy, cfg.mu_init, cfg.mu_max, cfg.print_level, cfg.ipopt, cfg.jit)


def build(shape: Shape, plan: PhasePlan, cfg: OcpConfig) -> BuiltOcp:
    """The solver for ``shape``, from the cache when the same shape was built before."""
    key = cache_key(shape, cfg)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    t0 = time.perf_counter()
    p = shape.params
    cover = geometry.disc_cover(p)
    D = cover.count
    eye = np.eye(D)
    bt = block_types(p, shape.substeps)
    pair_m, ob_m, bd_m = shape.margins
    polys = [(nv, rows(b, 4)) for nv, b in shape.polys]
    n_normals = sum(len(r) for _, r in polys)
    rr = rows(shape.rects, 5)
    lay = Layout.create(plan, n_normals, p.nx, p.nu, len(rr))
    # parameters: circles (3 each), then every polygon piece's vertices
    npar = 3 * shape.n_circles
    p_polys = []
    for nv in shape.piece_sizes:
        p_polys.append(slice(npar, npar + 2 * nv))
        npar += 2 * nv
    nlp = BlockNLP(lay.nw, npar)
    # dynamics
    for i in range(plan.n_phases):
        K = plan.last_node(i)
        k = np.arange(K)
        phase = np.searchsorted(plan.node_offsets, k, side="right") - 1
        z = np.concatenate([lay.x(i, k), lay.u(i, k), lay.x(i, k + 1), (lay.t0 + phase)[:, None]], axis=1)
        nlp.add(bt["dyn"], z, data=1.0 / np.asarray(plan.intervals)[phase][:, None])
    # Bezier hull of alpha and v1 on every interval (bounds in the driver's lbg/ubg)
    hull_parts = []
    for i in range(plan.n_phases):
        K = plan.last_node(i)
        k = np.arange(K)
        phase = np.searchsorted(plan.node_offsets, k, side="right") - 1
        xi = lay.x(i, k)
        ix = p.ix
        hull_parts.append(
            (
                np.concatenate(
                    [xi[:, [ix["alpha"], ix["omega"], ix["v1"], ix["a1"]]], (lay.t0 + phase)[:, None]], axis=1
                ),
                1.0 / np.asarray(plan.intervals)[phase][:, None],
            )
        )
    hull_rows = nlp.add(
        bt["hull"], np.concatenate([z for z, _ in hull_parts]), data=np.concatenate([d for _, d in hull_parts])
    )
    groups = []  # (kind, rows, first g row, g rows per row): the duals of one solve warm-start the next
    # agent pairs
    pr = rows(shape.pairs, 5)
    if len(pr):
        z = np.concatenate([_xs(lay, pr[:, 1], pr[:, 0]), _xs(lay, pr[:, 2], pr[:, 0])], axis=1)
        R = cover.radius[pr[:, 3]] + cover.radius[pr[:, 4]] + pair_m
        s = nlp.add(bt["pair"], z, data=np.concatenate([eye[pr[:, 3]], eye[pr[:, 4]], R[:, None]], axis=1))
        groups.append(("pairs", pr, s.start, 1))
    # agent pairs on the exact body rectangles: a separating line n . x = c per row, body a of i at
    # least rect_margin / 2 on its positive side, body b of j on its negative side (|n| <= 1: the
    # gap is at least rect_margin)
    line_idx = lay.s0 + 3 * np.arange(len(rr))[:, None] + np.arange(3)
    if len(rr):
        z = np.concatenate([_xs(lay, rr[:, 1], rr[:, 0]), _xs(lay, rr[:, 2], rr[:, 0]), line_idx], axis=1)
        eb = np.eye(len(p.body_rectangles()))
        s = nlp.add(
            bt["rect"],
            z,
            data=np.concatenate([eb[rr[:, 3]], eb[rr[:, 4]], np.full((len(rr), 1), shape.rect_margin / 2)], axis=1),
        )
        groups.append(("rects", rr, s.start, 9))
    # circles
    cr = rows(shape.circles, 4)
    if len(cr):
        z = _xs(lay, cr[:, 1], cr[:, 0])
        q = 3 * cr[:, 3:4] + np.arange(3)
        s = nlp.add(
            bt["circle"], z, q, np.concatenate([eye[cr[:, 2]], (cover.radius[cr[:, 2]] + ob_m)[:, None]], axis=1)
        )
        groups.append(("circles", cr, s.start, 1))
    # polygons
    normal_idx, nxt = [], lay.n0
    for nv, r in polys:
        nidx = nxt + 2 * np.arange(len(r))[:, None] + np.arange(2)
        nxt += 2 * len(r)
        normal_idx.append(nidx)
        if not len(r):
            continue
        z = np.concatenate([_xs(lay, r[:, 1], r[:, 0]), nidx], axis=1)
        q = np.array([np.arange(p_polys[k].start, p_polys[k].stop) for k in r[:, 3]])
        s = nlp.add(
            poly_block(p, nv), z, q, np.concatenate([eye[r[:, 2]], (cover.radius[r[:, 2]] + ob_m)[:, None]], axis=1)
        )
        groups.append((f"poly{nv}", r, s.start, nv + 1))
    # border
    br = rows(shape.border, 3)
    z = _xs(lay, br[:, 1], br[:, 0]) if len(br) else np.zeros((0, lay.nx))
    corners = np.eye(4 * len(p.body_rectangles()))
    border_rows = nlp.add(bt["border"], z, data=corners[br[:, 2]] if len(br) else None)
    groups.append(("border", br, border_rows.start, 2))
    monitor = Monitor(lay.nw, nlp.ng, npar)
    opts = {
        "ipopt.print_level": cfg.print_level,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.mumps_pivot_order": 0,
        "ipopt.linear_solver": "mumps",
        "ipopt.tol": cfg.tol,
        "ipopt.max_iter": cfg.max_iter,
        "ipopt.mu_strategy": cfg.mu_strategy,
        "ipopt.mu_init": cfg.mu_init,
        "ipopt.mu_max": cfg.mu_max,
        "error_on_fail": False,
        "iteration_callback": monitor,
    }
    opts.update({f"ipopt.{k}": v for k, v in cfg.ipopt})
    solver, _ = nlp.build(opts, jit=cfg.jit)
    built = BuiltOcp(
        shape,
        lay,
        solver,
        nlp.ng,
        border_rows,
        np.full(len(br), bd_m),
        normal_idx,
        time.perf_counter() - t0,
        monitor,
        hull_rows,
        slice(0, 3 * shape.n_circles),
        p_polys,
        groups,
        line_idx,
    )
    _CACHE[key] = built
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return built


def build_by(shape: Shape, plan: PhasePlan, cfg: OcpConfig, stop_at: float) -> BuiltOcp | None:
    """:func:`build`, or None when ``stop_at`` (perf_counter) passes during the assembly or the
    C compile (both poll the run budget: a large fleet's first build takes seconds)."""
    from ompl_mamp import budget

    try:
        with budget.run(time_limit=max(0.0, stop_at - time.perf_counter())):
            return build(shape, plan, cfg)
    except budget.DeadlineReached:
        return None


def _xs(lay: Layout, agents: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    out = np.empty((len(agents), lay.nx), dtype=np.int64)
    for i in np.unique(agents):
        sel = agents == i
        out[sel] = lay.x(int(i), nodes[sel])
    return out
