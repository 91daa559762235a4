"""The vehicle-model interface: what a planner needs to know about a vehicle, in one object.

In the spirit of OMPL's ``StateSpace`` and db-CBS's ``Robot``: a model is a frozen dataclass of
its parameters (lengths, bounds, body rectangles, cost weights) whose methods are the vehicle:
state and control names, the dynamics written once for numpy batches and CasADi symbols, the
bounds, the running cost, the rest state at a pose, the body poses and rectangles (covering
discs: ``statespaces.geometry.disc_cover``). Planners, primitives, the validator and step 2 take a
model and never restate its numbers. ``statespaces.vehicles`` is the registry by name.

Conventions every model keeps (the lattice, the primitives and the planners rely on them):

* the state starts with the pose ``(x, y, theta)`` of the reference axle (the rearmost one);
* the state ends with the steering angle ``alpha``, its rate ``omega``, the driven axle's speed
  ``v1`` and acceleration ``a1`` (``TAIL``: a trajectory's speed is ``x[:, SPEED]`` whatever the
  vehicle); the controls are ``(u_omega, u_a)``;
* ``joint_names`` are the articulation angles, bounded by ``beta_max``; at rest on the lattice
  every state but the pose and ``v1`` is zero;
* the running cost is ``time_weight + 0.5 (w_alpha alpha^2 + w_omega omega^2 + w_a a1^2 + w_u |u|^2)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar
from collections.abc import Sequence

import numpy as np

#: Every model's state ends with these: steering angle and rate, the driven axle's speed and
#: acceleration (so code that needs them works on any model's states by these negative indices).
TAIL = ("alpha", "omega", "v1", "a1")
OMEGA, SPEED, ACCEL = -3, -2, -1


@dataclass(frozen=True)
class BodyRectangle:
    """A rectangle in a body's own frame: x from ``rear`` to ``front`` about its axle."""

    rear: float
    front: float
    width: float

    @property
    def length(self) -> float:
        return self.front - self.rear


#: Parameters that may be zero or negative (weights; an off-axle hitch ahead of the axle).
_SIGNED = ("w_alpha", "w_omega", "w_a", "w_u", "M1")


# -- backend-neutral plumbing ----------------------------------------------
def is_casadi(x: Any) -> bool:
    return type(x).__module__.startswith("casadi")


def ops(x: Any):
    """The math module of x: casadi for CasADi symbols, numpy otherwise."""
    if is_casadi(x):
        import casadi as ca

        return ca
    return np


def split(x: Any, n: int) -> list:
    """The n components of x (last axis of a numpy batch, or the rows of a CasADi column)."""
    if is_casadi(x):
        return [x[i] for i in range(n)]
    x = np.asarray(x, dtype=float)
    if x.shape[-1] != n:
        raise ValueError(f"expected {n} components on the last axis, got shape {x.shape}")
    return [x[..., i] for i in range(n)]


def join(parts: Sequence, like: Any):
    """Stack components back into a state (numpy: on the last axis; CasADi: a column)."""
    if is_casadi(like):
        import casadi as ca

        return ca.vertcat(*parts)
    return np.stack(np.broadcast_arrays(*parts), axis=-1)


def hitch_speed_ratio(k: float, alpha_max: float, beta_max: float) -> float:
    """max of |cos(b) C| = |cos(b) + k sin(b) tan(alpha)| over |b| <= beta_max, |alpha| <= alpha_max: the
    speed of the axle behind an off-axle hitch relative to the towing axle's (k = offset / wheelbase).

    It is maximal at tan(b) = |k| tan(alpha_max) (value sqrt(1 + (k tan alpha_max)^2)) when that b is
    within bounds, else at b = beta_max; it is positive on the box, so this is also the maximum of its
    absolute value."""
    kt = abs(k) * math.tan(alpha_max)
    if math.atan(kt) <= beta_max:
        return math.sqrt(1.0 + kt * kt)
    return math.cos(beta_max) + kt * math.sin(beta_max)


@dataclass(frozen=True)
class VehicleModel:
    """Base of every vehicle model; subclasses are frozen dataclasses of their parameters.

    A subclass sets the ClassVars and writes ``dynamics`` and ``body_poses``; everything else
    (cost, RK4, simulation, bounds, rest state, files) follows from the conventions above. Its
    parameters must include ``L1`` (wheelbase of the steered unit), ``alpha_max``, ``omega_max``,
    ``u_omega_max``, ``v_max``, ``a_max``, ``u_a_max``, ``beta_max`` (when it has joints), one
    BodyRectangle per name in ``body_names`` and the cost weights."""

    #: registry name (``vehicle:`` in a scenario)
    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    #: where the numbers come from
    source: ClassVar[str] = ""
    state_names: ClassVar[tuple[str, ...]] = ()
    control_names: ClassVar[tuple[str, ...]] = ("u_omega", "u_a")
    #: the body rectangles, rear to front; ``body_poses`` lists their axle poses in this order
    body_names: ClassVar[tuple[str, ...]] = ()
    #: articulation angles (bounded by beta_max)
    joint_names: ClassVar[tuple[str, ...]] = ()
    #: state components that change sign under the mirror y -> -y
    mirror_names: ClassVar[tuple[str, ...]] = ()
    #: the length parameters along the chain from the reference axle to the front body's axle
    links: ClassVar[tuple[str, ...]] = ()
    #: turning radius (m) of the primitive generator's initial guess for free-end turns (a hint only)
    turn_radius_guess: ClassVar[float] = 40.0

    def __post_init__(self) -> None:
        if self.state_names and self.state_names[-len(TAIL) :] != TAIL:
            raise TypeError(f"{type(self).__name__}: the state must end with {TAIL}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, BodyRectangle):
                if not (value.front > value.rear and value.width > 0):
                    raise ValueError(f"vehicle body {f.name!r} has no area: {value}")
            elif not np.isfinite(value) or (value <= 0 and f.name not in _SIGNED):
                raise ValueError(f"vehicle parameter {f.name} must be finite and positive, got {value!r}")

    # -- names and sizes ----------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nu(self) -> int:
        return len(self.control_names)

    @cached_property
    def ix(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.state_names)}

    @property
    def mirror_state(self) -> np.ndarray:
        """Signs of the state components under the mirror y -> -y."""
        return np.array([-1.0 if n in self.mirror_names else 1.0 for n in self.state_names])

    @property
    def mirror_control(self) -> np.ndarray:
        return np.array([-1.0, 1.0])

    # -- the model ------------------------------------------------------------
    def dynamics(self, x: Any, u: Any):
        """State derivative x' = f(x, u), numpy batches or CasADi."""
        raise NotImplementedError

    def body_poses(self, x: Any) -> list[tuple[Any, Any, Any]]:
        """Axle poses (x, y, heading) of the bodies in ``body_names`` order; numpy batches or CasADi."""
        raise NotImplementedError

    def body_rectangles(self) -> list[BodyRectangle]:
        return [getattr(self, n) for n in self.body_names]

    def running_cost(self, x: Any, u: Any):
        """l(x, u) = time_weight + 0.5 (w_alpha alpha^2 + w_omega omega^2 + w_a a1^2 + w_u u'u)."""
        xs = split(x, self.nx)
        ix = self.ix
        al, om, a1 = xs[ix["alpha"]], xs[ix["omega"]], xs[ix["a1"]]
        u_om, u_a = split(u, self.nu)
        return self.time_weight + 0.5 * (
            self.w_alpha * al**2 + self.w_omega * om**2 + self.w_a * a1**2 + self.w_u * (u_om**2 + u_a**2)
        )

    def rk4_step(self, x: Any, u: Any, dt: Any, substeps: int = 1):
        """One zero-order-hold interval of length dt: (x_next, cost over the interval), by
        ``substeps`` RK4 steps of dt/substeps; numpy batches and CasADi symbols alike. For a numpy
        batch, dt may also be an array with one interval length per row."""
        h = dt / substeps
        hx = h[..., None] if isinstance(h, np.ndarray) and h.ndim else h  # per-row steps of the states
        cost = 0.0
        for _ in range(substeps):
            k1, c1 = self.dynamics(x, u), self.running_cost(x, u)
            x2 = x + 0.5 * hx * k1
            k2, c2 = self.dynamics(x2, u), self.running_cost(x2, u)
            x3 = x + 0.5 * hx * k2
            k3, c3 = self.dynamics(x3, u), self.running_cost(x3, u)
            x4 = x + hx * k3
            k4, c4 = self.dynamics(x4, u), self.running_cost(x4, u)
            x = x + hx / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            cost = cost + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        return x, cost

    def simulate(
        self, x0: np.ndarray, controls: np.ndarray, dt: float | np.ndarray, substeps: int = 10
    ) -> tuple[np.ndarray, float]:
        """ZOH simulation: states at every interval boundary (len(controls)+1, nx) and total cost."""
        controls = np.atleast_2d(np.asarray(controls, dtype=float))
        dts = np.broadcast_to(np.asarray(dt, dtype=float), (len(controls),))
        xs = np.empty((len(controls) + 1, self.nx))
        xs[0] = x0
        total = 0.0
        for k, (u, h) in enumerate(zip(controls, dts)):
            xs[k + 1], c = self.rk4_step(xs[k], u, h, substeps)
            total += float(c)
        return xs, total

    def casadi_functions(self, substeps: int = 1):
        """CasADi Functions f(x,u) and F(x,u,dt)->(x_next, cost) built from the same model (SX)."""
        import casadi as ca

        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        dt = ca.SX.sym("dt")
        f = ca.Function("f", [x, u], [self.dynamics(x, u)], ["x", "u"], ["xdot"])
        xn, c = self.rk4_step(x, u, dt, substeps)
        F = ca.Function("F", [x, u, dt], [xn, c], ["x", "u", "dt"], ["x_next", "cost"])
        return f, F

    # -- bounds and rest --------------------------------------------------------
    def _bound(self, name: str) -> float:
        if name in self.joint_names:
            return self.beta_max
        return {"alpha": self.alpha_max, "omega": self.omega_max, "v1": self.v_max, "a1": self.a_max}.get(name, np.inf)

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the state (position and heading are unbounded)."""
        ub = np.array([self._bound(n) for n in self.state_names])
        return -ub, ub

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ub = np.array([self.u_omega_max, self.u_a_max])
        return -ub, ub

    def rest_state(self, x: float, y: float, theta: float, v: float = 0.0) -> np.ndarray:
        """A straight, unsteered state at pose (x, y, theta) with speed v (lattice states look like this)."""
        s = np.zeros(self.nx)
        s[[0, 1, 2, self.ix["v1"]]] = x, y, theta, v
        return s

    # -- derived sizes ----------------------------------------------------------
    @property
    def min_turning_radius(self) -> float:
        """Of the steered unit's rear axle, at full steering (m)."""
        return self.L1 / math.tan(self.alpha_max)

    def extent(self) -> tuple[float, float]:
        """(rearmost, frontmost) body points along the heading at rest, from the reference axle (m)."""
        poses = self.body_poses(self.rest_state(0.0, 0.0, 0.0)[None])
        rears = [float(p[0][0]) + r.rear for p, r in zip(poses, self.body_rectangles())]
        fronts = [float(p[0][0]) + r.front for p, r in zip(poses, self.body_rectangles())]
        return min(rears), max(fronts)

    @property
    def reach(self) -> float:
        """Radius about the reference axle of a circle holding every body in every joint configuration."""
        ext = max(math.hypot(max(abs(r.rear), abs(r.front)), r.width / 2) for r in self.body_rectangles())
        return sum(abs(getattr(self, n)) for n in self.links) + ext

    @property
    def overall_length(self) -> float:
        lo, hi = self.extent()
        return hi - lo

    def lengths_on_grid(self, shares, resolution: float) -> tuple[float, ...]:
        """``shares`` of the vehicle's size, rounded to the grid (at least one cell), duplicates dropped.
        The size is the larger of the overall length (an articulated vehicle settles behind its
        tractor over about its length) and the turning diameter (a car's bound on a correction)."""
        size = max(self.overall_length, 2.0 * self.min_turning_radius)
        res = float(resolution)
        return tuple(dict.fromkeys(max(res, round(s * size / res) * res) for s in shares))

    def reference_speed_ratio(self) -> float:
        """max |speed of the reference axle| / |v1| over the bounds (the HLUT's fallback bound)."""
        return 1.0

    # -- files ------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The parameters (the model's name is not among them: see ``statespaces.vehicles``)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown {cls.name or 'vehicle'} parameters: {sorted(unknown)}")
        kwargs = {k: (BodyRectangle(**v) if isinstance(v, dict) else v) for k, v in data.items()}
        return cls(**kwargs)

    def describe(self) -> dict[str, Any]:
        """What `ompl-mamp vehicles --json` prints about this model."""
        params = {k: v for k, v in self.to_dict().items() if not isinstance(v, dict)}
        bodies = {
            n: {"rear": r.rear, "front": r.front, "width": r.width, "length": r.length}
            for n, r in zip(self.body_names, self.body_rectangles())
        }
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "states": list(self.state_names),
            "controls": list(self.control_names),
            "parameters": params,
            "bodies": bodies,
            "overall_length": round(self.overall_length, 6),
            "width": max(r.width for r in self.body_rectangles()),
            "min_turning_radius": round(self.min_turning_radius, 6),
        }


@dataclass(frozen=True)
class PaperLimits(VehicleModel):
    """The steering, speed and jerk bounds and the cost weights of the paper's truck, which every
    registered model shares (one time scale for a mixed fleet); a model overrides what differs."""

    alpha_max: float = 0.73
    omega_max: float = 0.8
    u_omega_max: float = 10.0
    v_max: float = 1.0
    a_max: float = 1.0
    u_a_max: float = 5.0
    # l = time_weight + 0.5 * (w_alpha a^2 + w_omega w^2 + w_a a1^2 + w_u |u|^2)
    time_weight: float = 1.0
    w_alpha: float = 1.0
    w_omega: float = 10.0
    w_a: float = 1.0
    w_u: float = 1.0
