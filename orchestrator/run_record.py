"""The run record: what ran (the system, its FMUs by digest, parameters, columns, versions) and how it ended
(status, steps, time reached, error, warnings, retries), which observers write as ``run.json``; and
:class:`RunResult`, the one result every way of running a system returns.

The execution decides nothing here: it hands its state to :func:`what_ran` once the run is set up and to
:func:`how_it_ended` when it ends, whatever ends it.
"""

from __future__ import annotations

import platform
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import CosimError

if TYPE_CHECKING:
    from .execution import Execution

ENDED_WELL = ("completed", "terminated")
"""The statuses of a run that reached its end: the stop time, or an FMU that asked to end it (fmi2Terminated)."""


@dataclass
class RunResult:
    """How one run ended: the result of :meth:`Execution.run <orchestrator.execution.Execution.run>`,
    :func:`~orchestrator.execution.run_system` (never raised, always returned) and the application's runs."""

    status: str  # completed | terminated | failed | interrupted
    steps: int  # communication steps done
    time: float | None  # the last communication point reached [s] (None: the run never started)
    wall_time: float  # [s]
    error: CosimError | None = None
    info: dict[str, Any] = field(default_factory=dict)  # the run record: what ran and how it ended (run.json)
    columns: list[str] = field(default_factory=list)  # the recorded variables, "component.variable"
    results: Any = None  # the recorded values as a structured numpy array, when kept in memory
    out_dir: Path | None = None  # where results.csv, run.json and fmu.log were written

    @property
    def ok(self) -> bool:
        return self.status in ENDED_WELL


def what_ran(execution: Execution) -> dict[str, Any]:
    """The first part of the record, written when the run starts: system, settings, FMUs, parameters, columns,
    versions."""
    from . import __version__

    return {
        "system": str(execution.system.path),
        "system_name": execution.system.name,
        "algorithm": execution.algorithm_name,
        "start_time": execution.start_time,
        "stop_time": execution.stop_time,
        "step_size": execution.step_size,
        "component_steps": {c: k * execution.step_size for c, k in execution.decimation.items()},
        "steps_planned": execution.n_steps,
        **({"last_step_size": execution.last_step} if execution.last_step != execution.step_size else {}),
        "record_every": execution.settings.record_every,
        "tolerance": dict(execution.tolerances),  # component -> relative tolerance given to it (None: not defined)
        "parameter_sets": execution.parameter_sets,
        "fmus": {
            name: {
                "source": str(execution.system.components[name].source),
                "sha256": a.sha256,
                "model_identifier": a.model_identifier,
                "guid": a.md.guid,
                "generation_tool": a.md.generationTool,
            }
            for name, a in execution.archives.items()
        },
        "parameters": {
            name: {k: v.value for k, v in values.items()}
            for name, values in (execution.wiring.parameters if execution.wiring else {}).items()
        },
        "columns": execution.columns,
        "column_types": execution.column_types,
        "versions": {
            "orchestrator": __version__,
            "python": platform.python_version(),
            "fmpy": __import__("fmpy").__version__,
        },
    }


def how_it_ended(execution: Execution, state: str, error: CosimError | None, signal_name: str = "") -> dict[str, Any]:
    """The final part of the record: the status, the steps and time reached, the error (file, component,
    variable, time), who ended the run early, the retried steps, the warnings; ``signal_name``: the signal that
    stopped it, if one did."""
    return {
        "system": str(execution.system.path),
        "status": state,
        "steps": execution.steps,
        "time_reached": execution.time_reached,
        "wall_time_s": _time.perf_counter() - execution.wall_start,
        "error": error.as_dict() if error else None,
        "terminated": execution.terminated,
        "retries": execution.retries,
        "warnings": execution.warnings,
        "notes": [],
        **({"signal": signal_name} if signal_name else {}),
    }
