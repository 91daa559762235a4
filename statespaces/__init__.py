"""What moves: the tractor-trailer model, its geometry and its OMPL state space."""

from statespaces.tractor_trailer import (  # noqa: F401
    CONTROL_NAMES,
    DEFAULT_PARAMS,
    NU,
    NX,
    STATE_NAMES,
    BodyRectangle,
    VehicleParams,
    dynamics,
    rest_state,
    rk4_step,
    running_cost,
    simulate,
)
