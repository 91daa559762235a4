"""The registry of vehicle models by name (db-CBS's robot factory): ``vehicle: <name>`` in a
scenario, ``ompl-mamp vehicles``, the files that record an agent's model.

Adding a model is one module in this package (a ``statespaces.model.VehicleModel`` subclass) and
one entry here; its primitive set and HLUT are built with ``ompl-mamp primitives build --vehicle
NAME`` and ``ompl-mamp hlut build --vehicle NAME``.
"""

from __future__ import annotations

from typing import Any

from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams
from statespaces.vehicles.car import Car
from statespaces.vehicles.semitrailer import TractorSemitrailer

#: The registered models; the first is the default (an agent without ``vehicle:``).
MODELS: tuple[type[VehicleModel], ...] = (
    VehicleParams,
    TractorSemitrailer,
    Car,
)
#: name -> model class
VEHICLES: dict[str, type[VehicleModel]] = {cls.name: cls for cls in MODELS}
DEFAULT_VEHICLE = VehicleParams.name
_DEFAULTS: dict[str, VehicleModel] = {DEFAULT_VEHICLE: DEFAULT_PARAMS}


def vehicle(name: str = DEFAULT_VEHICLE) -> VehicleModel:
    """The registered model ``name`` with its default parameters; KeyError naming the choices."""
    if name not in VEHICLES:
        raise KeyError(f"unknown vehicle {name!r}; registered: {', '.join(VEHICLES)}")
    if name not in _DEFAULTS:
        _DEFAULTS[name] = VEHICLES[name]()
    return _DEFAULTS[name]


def vehicle_from_record(name: str | None, params: dict[str, Any] | None = None) -> VehicleModel:
    """A model from a file's record: its name (None: the default) and its parameters (None: defaults)."""
    cls = type(vehicle(name or DEFAULT_VEHICLE))
    return cls.from_dict(params) if params else vehicle(cls.name)
