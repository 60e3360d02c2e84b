"""The execution: owns the FMU instances and the clock, and runs one co-simulation to its end.

An :class:`Execution` reads nothing and plots nothing: it takes a :class:`~orchestrator.ssp.SystemDescription`
(what is connected to what), an algorithm (how values cross the connections, :mod:`orchestrator.algorithms`)
and observers (who records, :mod:`orchestrator.observers`). It loads each FMU file once, instantiates a
component per use, applies parameters, initializes (propagating outputs to inputs inside initialization
mode), then steps at t_n = t0 + n h (never a sum of steps) to the stop time.

Whatever ends the run (the stop time, an error, Ctrl-C), observers are finished, so recorded results stay
on disk; instances are terminated and freed (except after fmi2Fatal, which allows no further call);
extracted FMUs are removed; and ``run.json`` says how the run ended.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import sys
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .algorithms import ALGORITHMS
from .errors import CosimError, FmuCallError, InterruptedRun, ParameterError
from .faults import Rollback, StepTimeoutInterrupt, Watchdog
from .fmu import DISCARD, WARNING, FmuArchive, FmuInstance
from .observers import CsvRecorder, Observer, ProgressBar
from .recording import select_columns
from .ssp import ParameterValue, SystemDescription, read_ssd, read_ssv, value_type
from .wiring import Wiring, resolve

DEFAULT_STEP = 0.01
EXIT_STUCK = 3  # exit status of a process ended by the watchdog


@dataclass
class RunSettings:
    """Experiment settings; ``None`` falls back to the system file, then to the defaults."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None
    record: Sequence[str] = ("*",)
    record_every: int = 1
    on_discard: str = "retry"  # "retry" (roll back and halve the step, when the FMUs allow it) or "stop"
    checkpoint_every: int = 100  # communication points between saved states, for a retry
    max_halvings: int = 4  # a discarded step is retried in 2, 4, ... 2**max_halvings sub-steps
    step_timeout: float | None = None  # wall-clock limit (s) of one doStep; None: no limit


@dataclass
class RunSummary:
    status: str
    steps: int
    time: float
    wall_time: float
    columns: list[str]
    out_dir: Path | None
    error: CosimError | None = None
    info: dict[str, Any] = field(default_factory=dict)


def parameter_overrides(
    parameter_sets: Iterable[str | Path] = (), values: Mapping[str, Any] | None = None
) -> dict[str, ParameterValue]:
    """``component.variable`` values from SSV files (later ones win), then from a plain mapping."""
    out: dict[str, ParameterValue] = {}
    for path in parameter_sets:
        out.update(read_ssv(path))
    for name, value in (values or {}).items():
        out[name] = ParameterValue(name, value_type(value)[0], value, "<command line>", None)
    return out


def _settle(value: ParameterValue, var_type: str) -> Any:
    if var_type == "Real":
        return float(value.value)
    if var_type in ("Integer", "Enumeration"):
        return int(value.value)
    return value.value


class Execution:
    """One co-simulation run of a system."""

    def __init__(
        self,
        system: SystemDescription | str | Path,
        settings: RunSettings | None = None,
        overrides: Mapping[str, ParameterValue] | None = None,
        observers: Sequence[Observer] = (),
        out_dir: str | Path | None = None,
        progress: bool = False,
        parameter_sets: Sequence[str | Path] = (),
        archives: Mapping[Path, FmuArchive] | None = None,
        csv_process: bool = False,
    ) -> None:
        self.system = system if isinstance(system, SystemDescription) else read_ssd(system)
        # Pre-loaded FMU archives by resolved path (e.g. a worker's cache): used as they are, not closed here.
        self._shared_archives = dict(archives or {})
        self.csv_process = csv_process  # format results.csv in a writer process (a spare core)
        self.settings = settings or RunSettings()
        self.overrides = dict(overrides or {})
        self.parameter_sets = [str(p) for p in parameter_sets]
        self.observers: list[Observer] = list(observers)
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.progress = progress
        self.archives: dict[str, FmuArchive] = {}
        self.instances: dict[str, FmuInstance] = {}
        self.wiring: Wiring | None = None
        self.columns: list[str] = []
        self.steps = 0
        self.time_reached: float | None = None
        self._initialized: set[str] = set()
        self._log_file = None
        self.retries: list[dict[str, Any]] = []  # discarded steps that were retried
        self._started: list[Observer] = []
        self._info: dict[str, Any] = {}
        self.run_info: dict[str, Any] = {}  # run.json's content once the run has ended
        self._wall0 = 0.0
        exp = self.system.experiment
        s = self.settings
        self.start_time = s.start_time if s.start_time is not None else exp.start_time
        self.stop_time = s.stop_time if s.stop_time is not None else exp.stop_time
        self.step_size = s.step_size if s.step_size is not None else (exp.step_size or DEFAULT_STEP)
        self.algorithm_name = s.algorithm or exp.algorithm or "gauss-seidel"
        file = str(self.system.path)
        if self.algorithm_name not in ALGORITHMS:
            raise CosimError(f"unknown algorithm {self.algorithm_name!r} ({', '.join(ALGORITHMS)})", file=file)
        if self.stop_time is None:
            raise CosimError("no stop time: give one or set DefaultExperiment stopTime", file=file)
        if not (self.step_size > 0 and math.isfinite(self.step_size)):
            raise CosimError(f"step size {self.step_size!r} must be a positive number", file=file)
        span = self.stop_time - self.start_time
        if span < 0:
            raise CosimError(f"stop time {self.stop_time} is before start time {self.start_time}", file=file)
        self.n_steps = round(span / self.step_size)
        if abs(self.n_steps * self.step_size - span) > 1e-9 * max(1.0, abs(self.stop_time)):
            raise CosimError(
                f"step {self.step_size!r} does not divide the interval [{self.start_time}, {self.stop_time}] "
                f"({span / self.step_size:.6g} steps)",
                file=file,
            )
        if self.settings.record_every < 1:
            raise CosimError(f"record_every = {self.settings.record_every} must be >= 1", file=file)

    # ------------------------------------------------------------------------------------ set-up
    def _log(self, component: str, status: int, text: str) -> None:
        if self._log_file is not None:
            self._log_file.write(f"[{component}] status {status}: {text}\n")

    def load(self) -> None:
        """Check and extract each FMU file once; instantiate one instance per component."""
        by_path: dict[Path, FmuArchive] = dict(self._shared_archives)
        for name, component in self.system.components.items():
            key = component.source.resolve()
            if key not in by_path:
                by_path[key] = FmuArchive(component.source, component=name)
            self.archives[name] = by_path[key]
        self.wiring = resolve(self.system, self.archives, self.overrides)
        for name in self.system.components:
            self.instances[name] = FmuInstance(self.archives[name], name, log_sink=self._log)

    def _record_columns(self) -> list[tuple[str, str]]:
        variables = {name: self.archives[name].md.modelVariables for name in self.system.components}
        chosen, unmatched = select_columns(variables, self.settings.record)
        exact = set(self.settings.record)
        unmatched += [f"{c}.{v.name} ({v.type})" for c, v in chosen if v.type != "Real" and f"{c}.{v.name}" in exact]
        chosen = [(c, v) for c, v in chosen if v.type == "Real"]
        if unmatched:
            raise CosimError(f"recorded variable pattern(s) match no Real variable: {', '.join(unmatched)}",
                             file=str(self.system.path))  # fmt: skip
        return [(c, v.name) for c, v in chosen]

    def apply_parameters(self) -> None:
        for name, values in self.wiring.parameters.items():
            inst = self.instances[name]
            for var_name, value in values.items():
                try:
                    inst.set_value(var_name, _settle(value, inst.variable(var_name).type))
                except FmuCallError as exc:
                    raise ParameterError(
                        f"the FMU rejected {var_name} = {value.value!r}: {exc.message}",
                        file=value.file,
                        line=value.line,
                        component=name,
                        variable=var_name,
                    ) from None

    def initialize(self, plan) -> None:
        for inst in self.instances.values():
            inst.time = self.start_time
            inst.call("setupExperiment", None, self.start_time, self.stop_time)
        for inst in self.instances.values():
            inst.call("enterInitializationMode")
            self._initialized.add(inst.name)
        plan.exchange(self.start_time)  # initial values reach the inputs inside initialization mode
        for inst in self.instances.values():
            inst.call("exitInitializationMode")

    # --------------------------------------------------------------------------------------- run
    def info(self) -> dict[str, Any]:
        from . import __version__

        return {
            "system": str(self.system.path),
            "system_name": self.system.name,
            "algorithm": self.algorithm_name,
            "start_time": self.start_time,
            "stop_time": self.stop_time,
            "step_size": self.step_size,
            "steps_planned": self.n_steps,
            "record_every": self.settings.record_every,
            "parameter_sets": self.parameter_sets,
            "fmus": {
                name: {
                    "source": str(self.system.components[name].source),
                    "sha256": a.sha256,
                    "model_identifier": a.model_identifier,
                    "guid": a.md.guid,
                    "generation_tool": a.md.generationTool,
                }
                for name, a in self.archives.items()
            },
            "parameters": {
                name: {k: v.value for k, v in values.items()}
                for name, values in (self.wiring.parameters if self.wiring else {}).items()
            },
            "versions": {
                "auv_cosim": __version__,
                "python": platform.python_version(),
                "fmpy": __import__("fmpy").__version__,
            },
        }

    def _write_run_json(self, info: dict[str, Any], status: dict[str, Any]) -> None:
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.out_dir / "run.json.part"
        tmp.write_text(json.dumps({**info, **status}, indent=2, default=str) + "\n")
        tmp.replace(self.out_dir / "run.json")

    def run(self) -> RunSummary:
        """Run to the stop time; on failure raise the CosimError after saving everything."""
        wall0 = self._wall0 = _time.perf_counter()
        observers = list(self.observers)
        error: CosimError | None = None
        unexpected: Exception | None = None
        state = "running"
        info: dict[str, Any] = {}
        started: list[Observer] = self._started
        try:
            if self.out_dir is not None:
                self.out_dir.mkdir(parents=True, exist_ok=True)
                self._log_file = open(self.out_dir / "fmu.log", "w", buffering=1)
                observers.insert(0, CsvRecorder(self.out_dir / "results.csv", process=self.csv_process))
            if self.progress:
                observers.append(ProgressBar(self.n_steps, label=self.system.name))
            self.load()
            record = self._record_columns()
            self.columns = [f"{c}.{v}" for c, v in record]
            plan = ALGORITHMS[self.algorithm_name]().plan(self.wiring, self.instances, record, str(self.system.path))
            info = self._info = self.info()
            info["columns"] = self.columns
            info["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            self._write_run_json(info, {"status": state})
            for obs in observers:
                obs.start(self.columns, info)
                started.append(obs)
            self.apply_parameters()
            self.initialize(plan)
            self._loop(plan, observers)
            state = "completed"
        except CosimError as exc:
            error, state = exc, "failed"
        except StepTimeoutInterrupt:  # the watchdog's interrupt landed outside the stepping loop
            state = "failed"
            error = CosimError(
                "a doStep exceeded the wall-clock limit", time=self.time_reached, file=str(self.system.path)
            )
        except KeyboardInterrupt:
            state = "interrupted"
            error = InterruptedRun("interrupted by the user", time=self.time_reached, file=str(self.system.path))
        except Exception as exc:  # a bug of ours or of an observer: record it, then let it propagate
            state, unexpected = "failed", exc
            error = CosimError(f"internal error: {type(exc).__name__}: {exc}", time=self.time_reached,
                               file=str(self.system.path))  # fmt: skip
        finally:
            wall = _time.perf_counter() - wall0
            status = {
                "status": state,
                "steps": self.steps,
                "time_reached": self.time_reached,
                "wall_time_s": wall,
                "error": error.as_dict() if error else None,
                "retries": self.retries,
            }
            for obs in started:
                try:
                    obs.finish(status)
                except Exception as exc:  # a failing recorder must not hide the run's own error
                    print(f"warning: observer {type(obs).__name__} failed to finish: {exc}", file=sys.stderr)
                    if error is None:
                        state = status["status"] = "failed"
                        error = CosimError(f"recording failed: {exc}", file=str(self.system.path))
                        status["error"] = error.as_dict()
            self.close()
            if not info:
                try:
                    info = self.info()
                except Exception:
                    info = {"system": str(self.system.path)}
            self._write_run_json(info, status)
            self.run_info = {**info, **status}
        summary = RunSummary(state, self.steps, self.time_reached, wall, self.columns, self.out_dir, error, info)
        if unexpected is not None:
            raise unexpected
        if error is not None:
            raise error
        return summary

    def _loop(self, plan, observers: Sequence[Observer]) -> None:
        t0, h, n_steps = self.start_time, self.step_size, self.n_steps
        s = self.settings
        every = s.record_every
        instances = [self.instances[c] for c in self.wiring.components]
        steppers = [(inst, inst.handle, inst.raw_do_step) for inst in instances]
        row = plan.row
        exchange = plan.exchange
        watchdog = None
        if s.step_timeout is not None:
            watchdog = Watchdog(s.step_timeout, self._abandon)
            watchdog.start()
        rollback, no_rollback = None, "retrying is off (on_discard = 'stop')"
        if s.on_discard == "retry":
            no_rollback = Rollback.possible(instances)
            if no_rollback is None:
                rollback = Rollback(instances, s.checkpoint_every, s.max_halvings, watchdog)
        try:
            for n in range(n_steps + 1):
                t = t0 + n * h
                exchange(t)
                self.time_reached = t
                if n % every == 0 or n == n_steps:
                    for obs in observers:
                        obs.sample(n, t, row)
                if n == n_steps:
                    break
                if rollback is not None:
                    rollback.maybe_checkpoint(n)
                for inst, handle, do_step in steppers:
                    if watchdog is not None:
                        watchdog.arm(inst, t)
                    status = do_step(handle, t, h, 1)
                    if watchdog is not None:
                        watchdog.disarm()
                    if status > WARNING:
                        inst.time = t
                        if status != DISCARD:
                            raise inst.fail("fmi2DoStep", status)
                        if rollback is None:
                            raise FmuCallError(
                                "fmi2DoStep returned Discard (the FMU could not complete the step) and the step "
                                f"cannot be retried: {no_rollback}" + inst._last_messages(),
                                status=DISCARD, function="fmi2DoStep", file=inst.archive.path, component=inst.name,
                                time=t,
                            )  # fmt: skip
                        sub_steps = 2 ** rollback.retry(n, t0, h, exchange, inst)
                        self.retries.append({"time": t, "component": inst.name, "sub_steps": sub_steps})
                        break
                self.steps = n + 1
        except StepTimeoutInterrupt:
            raise watchdog.fired from None
        except FmuCallError as exc:
            if watchdog is not None and watchdog.fired is not None:
                raise watchdog.fired from exc
            raise
        finally:
            if watchdog is not None:
                watchdog.stop()
            if rollback is not None:
                rollback.close()

    def _abandon(self, error: CosimError) -> None:
        """From the watchdog: an FMU is stuck in native code. Save what was recorded, say so, end the process."""
        error.message += "; the FMU was stuck in native code, so the process ended without freeing it"
        error.args = (error.describe(),)
        status = {
            "status": "failed",
            "steps": self.steps,
            "time_reached": self.time_reached,
            "wall_time_s": _time.perf_counter() - self._wall0,
            "error": error.as_dict(),
            "retries": self.retries,
        }
        for obs in self._started:
            try:
                obs.finish(status)
            except Exception as exc:
                print(f"warning: observer {type(obs).__name__} failed to finish: {exc}", file=sys.stderr)
        self._write_run_json(self._info, status)
        shared = {id(a) for a in self._shared_archives.values()}
        for archive in set(self.archives.values()):
            if id(archive) not in shared:
                archive.close()
        print(f"auv-cosim: error: {error}", file=sys.stderr, flush=True)
        os._exit(EXIT_STUCK)

    def close(self) -> None:
        """Terminate and free every instance, remove extracted FMUs. Safe to call twice."""
        for name, inst in self.instances.items():
            if inst.freed:
                continue
            if name in self._initialized and not inst.fatal:
                try:
                    inst.slave.fmi2Terminate(inst.slave.component)
                except Exception:
                    pass
            inst.free()
        shared = {id(a) for a in self._shared_archives.values()}
        for archive in set(self.archives.values()):
            if id(archive) not in shared:
                archive.close()
        if self._log_file is not None:
            self._log_file.close()
            self._log_file = None


@dataclass
class RunOutcome:
    """How one run ended (:func:`run_system`): never raised, always returned."""

    status: str  # completed | failed | interrupted | terminated
    steps: int
    time: float | None
    wall_time: float
    error: CosimError | None
    info: dict[str, Any]
    results: Any = None  # the recorded values as a structured numpy array, when kept in memory
    out_dir: Path | None = None

    @property
    def ok(self) -> bool:
        return self.status in ("completed", "terminated")


def run_system(
    system: SystemDescription | str | Path,
    *,
    settings: RunSettings | None = None,
    parameter_sets: Sequence[str | Path] = (),
    parameters: Mapping[str, Any] | None = None,
    overrides: Mapping[str, ParameterValue] | None = None,
    out_dir: str | Path | None = None,
    keep: bool = True,
    observers: Sequence[Observer] = (),
    archives: Mapping[Path, FmuArchive] | None = None,
    progress: bool = False,
    csv_process: bool = False,
) -> RunOutcome:
    """Run a system once and say how it went: the one "run one task" of every caller (a command, a worker
    of ``compare``, a sweep sample, the verification).

    Parameters come from ``parameter_sets`` (SSV files, later ones win), then ``parameters``
    (``{"controller.alpha1_x": 1.0}``), then ``overrides`` (already typed values). ``keep``: the recorded
    values in :attr:`RunOutcome.results`; ``out_dir``: results.csv, run.json and fmu.log there. A
    :class:`CosimError` (a bad file, a rejected parameter, an FMU that fails, a run that diverges) is
    returned in the outcome, with everything recorded up to it; anything else (a bug) propagates.
    """
    from .observers import MemoryRecorder

    t0 = _time.perf_counter()
    memory = MemoryRecorder() if keep else None
    values = parameter_overrides(parameter_sets, parameters)
    values.update(overrides or {})
    try:
        execution = Execution(
            system,
            settings,
            values,
            [*([memory] if memory else []), *observers],
            out_dir,
            progress,
            parameter_sets,
            archives=archives,
            csv_process=csv_process,
        )
    except CosimError as exc:
        return RunOutcome("failed", 0, None, _time.perf_counter() - t0, exc, {}, None, None)
    try:
        summary = execution.run()
        status, error = summary.status, None
    except CosimError as exc:
        status, error = ("interrupted" if isinstance(exc, InterruptedRun) else "failed"), exc
    return RunOutcome(
        status,
        execution.steps,
        execution.time_reached,
        _time.perf_counter() - t0,
        error,
        execution.run_info,
        memory.result() if memory is not None and memory.columns else None,
        execution.out_dir,
    )


def simulate(
    system: SystemDescription | str | Path,
    *,
    stop_time: float | None = None,
    step_size: float | None = None,
    start_time: float | None = None,
    algorithm: str | None = None,
    parameter_sets: Sequence[str | Path] = (),
    parameters: Mapping[str, Any] | None = None,
    record: Sequence[str] = ("*",),
    record_every: int = 1,
    out_dir: str | Path | None = None,
    observers: Sequence[Observer] = (),
    progress: bool = False,
):
    """Run a system and return its recorded results as a structured numpy array (and write them to
    ``out_dir`` when given). Parameters: SSV files, then ``parameters`` (``{"controller.alpha1_x": 1.0}``)."""
    from .observers import MemoryRecorder

    memory = MemoryRecorder()
    execution = Execution(
        system,
        RunSettings(start_time, stop_time, step_size, algorithm, tuple(record), record_every),
        parameter_overrides(parameter_sets, parameters),
        [memory, *observers],
        out_dir,
        progress,
        parameter_sets,
    )
    execution.run()
    return memory.result()
