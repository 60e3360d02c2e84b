"""Run one of our SSP systems in libcosim (libcosimpy, DNV/NTNU/SINTEF's co-simulation engine) for the tests.

libcosim reads no parameter sets of ours, so the components, connections and parameter values are taken
from the same SSP files our master reads and handed to libcosim through its API: local slaves, initial
values, real connections, a fixed-step execution (its algorithm steps every slave from t_n and then
transfers the outputs, Jacobi-like) and a last-value observer read after every step.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from orchestrator.execution import parameter_overrides
from orchestrator.ssp import read_ssd


def run_in_libcosim(
    system: Path, parameter_sets: Sequence[Path], stop_time: float, step: float, record: Sequence[str]
) -> dict[str, np.ndarray]:
    """Columns ``time`` and each of ``record`` (``component.variable``) at t = h, 2 h, ..., stop_time."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)

    ssd = read_ssd(system)
    nanoseconds = round(step * 1e9)
    execution = CosimExecution.from_step_size(nanoseconds)
    index, variables, slaves = {}, {}, []
    for name, component in ssd.components.items():
        slave = CosimLocalSlave(fmu_path=str(component.source), instance_name=name)
        slaves.append(slave)  # kept alive for the execution
        index[name] = execution.add_local_slave(slave)
        assert index[name] >= 0, f"libcosim could not load {component.source}"
        variables[name] = {v.name: v for v in read_model_description(str(component.source)).modelVariables}
    setters = {"Real": execution.real_initial_value, "Integer": execution.integer_initial_value,
               "Boolean": execution.boolean_initial_value, "String": execution.string_initial_value}  # fmt: skip
    for key, value in {**ssd.parameters, **parameter_overrides(parameter_sets)}.items():
        component, _, name = key.partition(".")
        var = variables[component][name]
        converted = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[var.type](value.value)
        assert setters[var.type](index[component], var.valueReference, converted), f"libcosim refused {key}"
    for c in ssd.connections:
        status = execution.connect_real_variables(
            index[c.start_element], variables[c.start_element][c.start_connector].valueReference,
            index[c.end_element], variables[c.end_element][c.end_connector].valueReference,
        )  # fmt: skip
        assert status == 0, f"libcosim could not connect {c}"
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    columns = {c: [] for c in ("time", *record)}
    refs = [(c.partition(".")[0], variables[c.partition(".")[0]][c.partition(".")[2]].valueReference) for c in record]
    steps = round(stop_time / step)
    for n in range(1, steps + 1):  # the observer has values once the execution has stepped
        assert execution.step(), f"libcosim failed at step {n}"
        columns["time"].append(execution.status().current_time * 1e-9)
        for column, (component, vr) in zip(record, refs, strict=True):
            columns[column].append(observer.last_real_values(index[component], [vr])[0])
    return {k: np.array(v) for k, v in columns.items()}
