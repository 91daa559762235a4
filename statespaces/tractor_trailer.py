"""The general 2-trailer with off-axle hitching: parameters, kinematics, cost, RK4.

Everything here is written once and works on numpy arrays (vectorised over a
leading batch axis, components on the last axis) and on CasADi SX/MX column
vectors. The numpy simulator, the CasADi OCPs and the OMPL propagator all call
these functions; nothing else may restate the model or its numbers.

``VehicleParams`` is the 2-trailer's model object (``statespaces.model.VehicleModel``); the
module-level names (``NX``, ``IX``, ``dynamics``, ``rk4_step``, ...) are its aliases, and the
functions take any model as ``p``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from statespaces.model import BodyRectangle, PaperLimits, VehicleModel, hitch_speed_ratio
from statespaces.model import is_casadi as _is_casadi  # noqa: F401
from statespaces.model import join as _join
from statespaces.model import ops as _ops
from statespaces.model import split as _split

#: Names of the state components, in order.
STATE_NAMES = ("x3", "y3", "theta3", "beta3", "beta2", "alpha", "omega", "v1", "a1")
#: Names of the control components, in order.
CONTROL_NAMES = ("u_omega", "u_a")
NX = len(STATE_NAMES)
NU = len(CONTROL_NAMES)
IX = {name: i for i, name in enumerate(STATE_NAMES)}

__all__ = [
    "BodyRectangle",
    "VehicleModel",
    "VehicleParams",
    "DEFAULT_PARAMS",
    "STATE_NAMES",
    "CONTROL_NAMES",
    "NX",
    "NU",
    "IX",
    "dynamics",
    "running_cost",
    "rk4_step",
    "simulate",
    "rest_state",
    "wrap_angle",
    "casadi_functions",
    "hitch_speed_ratio",
]


@dataclass(frozen=True)
class VehicleParams(PaperLimits):
    """The general 2-trailer (truck, dolly, semitrailer; off-axle hitch): the paper's vehicle.

    Its fields are its lengths, bounds, bodies and cost weights; its methods
    (``statespaces.model.VehicleModel``) are the vehicle."""

    name: ClassVar[str] = "two-trailer"
    description: ClassVar[str] = "truck + dolly + semitrailer, off-axle hitch (the paper's general 2-trailer)"
    source: ClassVar[str] = "the paper (docs/design.md, 'The vehicle')"
    state_names: ClassVar[tuple[str, ...]] = STATE_NAMES
    body_names: ClassVar[tuple[str, ...]] = ("trailer", "dolly", "truck")
    joint_names: ClassVar[tuple[str, ...]] = ("beta3", "beta2")
    mirror_names: ClassVar[tuple[str, ...]] = ("y3", "theta3", "beta3", "beta2", "alpha", "omega")
    links: ClassVar[tuple[str, ...]] = ("L3", "L2", "M1")

    L1: float = 4.62  # truck wheelbase
    M1: float = 1.48  # hitch behind the truck's rear axle
    L2: float = 3.33  # hitch to dolly axle
    L3: float = 8.00  # dolly axle to semitrailer axle
    beta_max: float = 0.87
    trailer: BodyRectangle = field(default_factory=lambda: BodyRectangle(-3.0, 9.0, 2.5))
    dolly: BodyRectangle = field(default_factory=lambda: BodyRectangle(-1.0, 1.0, 2.5))
    truck: BodyRectangle = field(default_factory=lambda: BodyRectangle(-1.8, 6.0, 2.5))
    # the steering, speed and jerk bounds and the cost weights: PaperLimits

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.M1 <= 0:
            raise ValueError(f"vehicle parameter M1 must be finite and positive, got {self.M1!r}")

    def dynamics(self, x: Any, u: Any):
        """State derivative x' = f(x, u) (docs/design.md: with the cos(beta2) factor in x3', y3')."""
        p = self
        m = _ops(x)
        _, _, th3, b3, b2, al, om, v1, a1 = _split(x, NX)
        u_om, u_a = _split(u, NU)
        tan_al = m.tan(al)
        C = 1 + p.M1 / p.L1 * m.tan(b2) * tan_al
        v2 = v1 * m.cos(b2) * C  # dolly axle speed
        v3 = v2 * m.cos(b3)  # semitrailer axle speed
        parts = [
            v3 * m.cos(th3),
            v3 * m.sin(th3),
            v2 * m.sin(b3) / p.L3,
            v1 * m.cos(b2) * ((m.tan(b2) - p.M1 / p.L1 * tan_al) / p.L2 - m.sin(b3) * C / p.L3),
            v1 * (tan_al / p.L1 - m.sin(b2) / p.L2 + p.M1 / (p.L1 * p.L2) * m.cos(b2) * tan_al),
            om,
            u_om,
            a1,
            u_a,
        ]
        return _join(parts, x)

    def body_poses(self, x: Any) -> list[tuple[Any, Any, Any]]:
        """Axle poses of semitrailer, dolly and truck: dolly axle = trailer axle + L3 (cos th3, sin th3);
        hitch = dolly axle + L2 (cos th2, sin th2); truck rear axle = hitch + M1 (cos th1, sin th1)."""
        p = self
        m = _ops(x)
        x3, y3, th3, b3, b2 = _split(x, NX)[:5]
        th2 = th3 + b3
        th1 = th2 + b2
        xd, yd = x3 + p.L3 * m.cos(th3), y3 + p.L3 * m.sin(th3)
        xh, yh = xd + p.L2 * m.cos(th2), yd + p.L2 * m.sin(th2)
        xt, yt = xh + p.M1 * m.cos(th1), yh + p.M1 * m.sin(th1)
        return [(x3, y3, th3), (xd, yd, th2), (xt, yt, th1)]

    def reference_speed_ratio(self) -> float:
        """max |v3 / v1| = max cos(beta3) |cos(beta2) C| over |beta2|, |beta3| <= beta_max, |alpha| <= alpha_max
        (cos(beta3) <= 1; the rest is ``hitch_speed_ratio``)."""
        return hitch_speed_ratio(self.M1 / self.L1, self.alpha_max, self.beta_max)


DEFAULT_PARAMS = VehicleParams()


# -- the model as functions (the 2-trailer by default; any model through ``p``) ------------
def dynamics(x: Any, u: Any, p: VehicleModel = DEFAULT_PARAMS):
    """State derivative x' = f(x, u) of model ``p``."""
    return p.dynamics(x, u)


def running_cost(x: Any, u: Any, p: VehicleModel = DEFAULT_PARAMS):
    """l(x, u) = 1 + 0.5 (alpha^2 + 10 omega^2 + a1^2 + u'u) with the weights of ``p``."""
    return p.running_cost(x, u)


def rk4_step(x: Any, u: Any, dt: Any, p: VehicleModel = DEFAULT_PARAMS, substeps: int = 1):
    """One zero-order-hold interval of length dt: returns (x_next, cost over the interval).

    Works for numpy batches and CasADi symbols alike; ``substeps`` RK4 steps of dt/substeps.
    For a numpy batch, dt may also be an array with one interval length per row.
    """
    return p.rk4_step(x, u, dt, substeps)


def simulate(
    x0: np.ndarray, controls: np.ndarray, dt: float | np.ndarray, p: VehicleModel = DEFAULT_PARAMS, substeps: int = 10
) -> tuple[np.ndarray, float]:
    """ZOH simulation: states at every interval boundary (len(controls)+1, nx) and total cost."""
    return p.simulate(x0, controls, dt, substeps)


def wrap_angle(a: Any) -> Any:
    """Angle to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def rest_state(x: float, y: float, theta: float, v: float = 0.0, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    """A straight, unsteered state with speed v (lattice states look like this)."""
    return p.rest_state(x, y, theta, v)


def casadi_functions(p: VehicleModel = DEFAULT_PARAMS, substeps: int = 1):
    """CasADi Functions f(x,u) and F(x,u,dt)->(x_next, cost) built from the same model (SX)."""
    return p.casadi_functions(substeps)
