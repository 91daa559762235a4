"""A tractor-semitrailer with an off-axle hitch: the most common truck on EU roads.

State x = [x2, y2, theta2, beta2, alpha, omega, v1, a1]: (x2, y2, theta2) is the pose of the
semitrailer's axle (group centre), beta2 = theta1 - theta2 the articulation angle (theta1 the
tractor), alpha the steering angle, v1 the tractor's rear-axle speed. The kingpin sits M1 behind
the tractor's rear axle (negative: ahead of it, as a fifth wheel does), L2 ahead of the trailer
axle. With C = 1 + M1/L1 tan(beta2) tan(alpha) (the first link of the general 2-trailer):

    x2' = v1 cos(beta2) C cos(theta2),  y2' = v1 cos(beta2) C sin(theta2)
    theta2' = v1 (sin(beta2) - M1/L1 cos(beta2) tan(alpha)) / L2
    beta2' = v1 (tan(alpha)/L1 - sin(beta2)/L2 + M1/(L1 L2) cos(beta2) tan(alpha))

Dimensions (a 4x2 tractor with a 13.6 m box semitrailer, the EU standard combination):
Council Directive 96/53/EC as amended by Directive (EU) 2015/719, Annex I, 1.1 and 1.6: an
articulated vehicle is at most 16.50 m long and 2.55 m wide, the kingpin at most 12.00 m from the
rear of the semitrailer and at most 2.04 m (horizontal radius) from any point of its front. We take
kingpin-to-rear 12.00 m and kingpin 1.60 m behind the front wall (radius to the front corners
sqrt(1.6^2 + 1.275^2) = 2.05 m, at the limit as built), kingpin to the centre of the tridem axle
group 7.70 m, a tractor wheelbase of 3.70 m with the fifth wheel 0.50 m ahead of the drive axle and
the cab front 5.00 m ahead of the drive axle, which makes the combination 16.50 m long. Steering
and speed bounds and the cost weights are the 2-trailer's (``PaperLimits``: the same drivers, the
same yard speeds).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from statespaces.model import BodyRectangle, PaperLimits, hitch_speed_ratio, join, ops, split


@dataclass(frozen=True)
class TractorSemitrailer(PaperLimits):
    name: ClassVar[str] = "semitrailer"
    description: ClassVar[str] = "4x2 tractor + 13.6 m semitrailer, off-axle fifth wheel (EU, 16.5 m)"
    source: ClassVar[str] = (
        "Council Directive 96/53/EC as amended by Directive (EU) 2015/719, Annex I 1.1, "
        "1.6 (16.50 m, 12.00 m kingpin to rear, 2.04 m front radius, 2.55 m wide)"
    )
    state_names: ClassVar[tuple[str, ...]] = ("x2", "y2", "theta2", "beta2", "alpha", "omega", "v1", "a1")
    body_names: ClassVar[tuple[str, ...]] = ("trailer", "tractor")
    joint_names: ClassVar[tuple[str, ...]] = ("beta2",)
    mirror_names: ClassVar[tuple[str, ...]] = ("y2", "theta2", "beta2", "alpha", "omega")
    links: ClassVar[tuple[str, ...]] = ("L2", "M1")

    L1: float = 3.70  # tractor wheelbase
    M1: float = -0.50  # kingpin behind the tractor's rear axle (negative: ahead of it)
    L2: float = 7.70  # kingpin to the semitrailer's axle-group centre
    beta_max: float = 0.87
    trailer: BodyRectangle = field(default_factory=lambda: BodyRectangle(-4.3, 9.3, 2.55))
    tractor: BodyRectangle = field(default_factory=lambda: BodyRectangle(-1.0, 5.0, 2.55))

    def dynamics(self, x: Any, u: Any):
        m = ops(x)
        _, _, th2, b2, al, om, v1, a1 = split(x, self.nx)
        u_om, u_a = split(u, self.nu)
        tan_al = m.tan(al)
        k = self.M1 / self.L1
        v2 = v1 * m.cos(b2) * (1 + k * m.tan(b2) * tan_al)  # trailer axle speed
        th2_dot = v1 * (m.sin(b2) - k * m.cos(b2) * tan_al) / self.L2
        return join([v2 * m.cos(th2), v2 * m.sin(th2), th2_dot, v1 * tan_al / self.L1 - th2_dot, om, u_om, a1, u_a], x)

    def body_poses(self, x: Any) -> list[tuple[Any, Any, Any]]:
        """Trailer axle; kingpin = trailer axle + L2 (cos th2, sin th2); tractor rear axle = kingpin +
        M1 (cos th1, sin th1)."""
        m = ops(x)
        x2, y2, th2, b2 = split(x, self.nx)[:4]
        th1 = th2 + b2
        xk, yk = x2 + self.L2 * m.cos(th2), y2 + self.L2 * m.sin(th2)
        return [(x2, y2, th2), (xk + self.M1 * m.cos(th1), yk + self.M1 * m.sin(th1), th1)]

    def reference_speed_ratio(self) -> float:
        return hitch_speed_ratio(self.M1 / self.L1, self.alpha_max, self.beta_max)
