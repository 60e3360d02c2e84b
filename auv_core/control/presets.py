"""Controller parameter presets from ``auv_core/data/controllers.toml`` (docs/MODEL.md sections 7.1-7.3).

Each controller kind of the registry (``dlismc``, ``pid``, ``dlpid``, ...) has a ``defaults`` table of options
shared by its presets (filter time constants, limits, anti-windup, compensation) and one table per preset
(``paper``, ``tuned``) with the gains, which may also override options. :func:`controller_preset` merges them with
the vehicle model parameters the controller carries and returns the complete FMU parameter set,
validated. The FMUs' start values are the ``paper`` presets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..params import ParameterError, load_toml, vehicle_preset
from .common import ParameterSpec, validate_parameters
from .registry import controllers

CONTROLLERS = {kind: entry.module for kind, entry in controllers().items()}
"""Controller kind -> its core module (with ``PARAMETERS`` and ``OUTPUT_DEPENDENCIES``), from the registry
(:mod:`auv_core.control.registry`)."""

CLASSES = {kind: entry.core_class for kind, entry in controllers().items()}
"""Controller kind -> its core class."""

DATA_FILE = "controllers.toml"


def parameter_specs(kind: str) -> tuple[ParameterSpec, ...]:
    """The parameter specifications of a controller kind, in FMU declaration order."""
    if kind not in CONTROLLERS:
        raise KeyError(f"no controller kind {kind!r} (have: {', '.join(CONTROLLERS)})")
    return CONTROLLERS[kind].PARAMETERS


def available_presets(kind: str) -> list[str]:
    """Preset names of a controller kind in ``controllers.toml``."""
    parameter_specs(kind)
    table = load_toml(DATA_FILE).get(kind, {})
    return [name for name, value in table.items() if isinstance(value, dict) and name != "defaults"]


def controller_preset(kind: str, name: str, vehicle: str = "standin") -> dict[str, Any]:
    """The complete FMU parameter set of controller ``kind`` for preset ``name``.

    Parameter name -> value (float for Reals, bool for Booleans; ``c_cor`` int and ``reaction_torque_mode``
    str for the model), covering every parameter of the controller's FMU: the preset's gains over the
    kind's ``defaults`` table, and the controller's vehicle-model parameters from ``vehicle_preset(vehicle)``.
    Raises ``KeyError`` for an unknown kind or preset and :class:`~auv_core.params.ParameterError` naming a
    missing, unknown or invalid entry.
    """
    specs = parameter_specs(kind)
    table = load_toml(DATA_FILE).get(kind, {})
    if name not in table or name == "defaults" or not isinstance(table[name], dict):
        raise KeyError(f"{DATA_FILE}: no {kind} preset {name!r} (have: {', '.join(available_presets(kind))})")
    owner = f"{DATA_FILE} [{kind}.{name}]"
    model_names = {s.name for s in specs if s.rule == "model"}
    entries: dict[str, Any] = {}
    for source in (table.get("defaults", {}), table[name]):
        for key, value in source.items():
            if key == "description":
                continue
            if key in model_names:
                raise ParameterError(key, value, "is a vehicle-model parameter: it comes from vehicles.toml", owner)
            entries[key] = value
    model = vehicle_preset(vehicle).as_dict()
    entries.update({n: model[n] for n in model_names})
    return validate_parameters(specs, entries, owner)


def make_controller(kind: str, parameters: Mapping[str, Any], owner: str = "") -> Any:
    """A controller core object of ``kind`` built from a complete parameter set."""
    parameter_specs(kind)
    return CLASSES[kind](parameters, owner)
