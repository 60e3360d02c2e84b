"""The execution: owns the FMU instances and the clock, and runs one co-simulation to its end.

An :class:`Execution` takes a :class:`~orchestrator.ssp.SystemDescription` (what is connected to what),
settings (checked by :mod:`orchestrator.settings`; which algorithm, :mod:`orchestrator.algorithms`, steps
it) and observers (who records and reports, :mod:`orchestrator.observers`); it knows no observer by name. It
loads each FMU file once, instantiates a component per use, and initializes in the order FMI 2.0 prescribes
and other masters (fmpy, libcosim) follow: ``fmi2SetupExperiment``, then the parameters and start values,
then ``fmi2EnterInitializationMode``, the initial exchange, ``fmi2ExitInitializationMode``; then it reads
back every value it set, so an FMU that ignored one is an error, not a silently different run. It steps at
t_n = t0 + n h (never a sum of steps) to the stop time, or until an FMU asks to end the run.

Whatever ends the run (the stop time, an FMU that terminates, an error, Ctrl-C or SIGTERM), observers are
finished, so recorded results stay on disk; instances are terminated and freed (except after fmi2Fatal,
which allows no further call); extracted FMUs are removed; and the run record
(:mod:`orchestrator.run_record`) says how the run ended. A signal is not raised inside an FMU: it is noted
and the run stops between two communication steps as ``interrupted``, with the last step reached recorded
(:class:`~orchestrator.signals.StopRequest`). With a ``step_timeout`` every FMI call, from instantiation to
freeing, is watched (:class:`~orchestrator.faults.Watchdog`). A run is refused before anything is loaded if
its step count exceeds ``max_steps``. Every way of running returns one
:class:`~orchestrator.run_record.RunResult`.
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
import os
import signal
import sys
import time as _time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .algorithms import StepRefused, make_algorithm
from .errors import CosimError, FmuCallError, InterruptedRun, ParameterError
from .faults import NO_GUARD, RetryOnDiscard, StepTimeoutInterrupt, Watchdog, discard_error
from .fmu import FmuArchive, FmuInstance, open_instance
from .limits import EXIT_STUCK
from .observers import MemoryRecorder, Observer, ProgressBar, output_observers
from .recording import select_columns, unmatched_text, unrecordable
from .run_record import RunResult, how_it_ended, what_ran
from .settings import DEFAULT_STEP, RunSettings, plan_run, time_grid  # noqa: F401 (DEFAULT_STEP, time_grid re-exported)
from .signals import StopRequest
from .ssp import ParameterValue, SystemDescription, parameter_overrides
from .systems import read_system
from .wiring import Wiring, resolve

log = logging.getLogger("orchestrator")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


class Execution:
    """One co-simulation run of a system."""

    def __init__(
        self,
        system: SystemDescription | str | Path,
        settings: RunSettings | None = None,
        overrides: Mapping[str, ParameterValue] | None = None,
        observers: Sequence[Observer] = (),
        parameter_sets: Sequence[str | Path] = (),
        archives: Mapping[Path, FmuArchive] | None = None,
    ) -> None:
        self.system = system if isinstance(system, SystemDescription) else read_system(system)  # .ssd or .fmu
        # Pre-loaded FMU archives by resolved path (e.g. a worker's cache): used as they are, not closed here.
        self._shared_archives = dict(archives or {})
        self.settings = settings or RunSettings()
        self.overrides = dict(overrides or {})
        self.parameter_sets = [str(p) for p in parameter_sets]
        self.observers: list[Observer] = list(observers)
        self.archives: dict[str, FmuArchive] = {}
        self.instances: dict[str, FmuInstance] = {}
        self.wiring: Wiring | None = None
        self.columns: list[str] = []
        self.column_types: list[str] = []
        self.steps = 0
        self.time_reached: float | None = None
        self.terminated: dict[str, Any] | None = None  # who ended the run early, and when
        self.warnings: list[str] = []
        self.retries: list[dict[str, Any]] = []  # discarded steps that were retried
        self.tolerances: dict[str, float | None] = {}  # component -> the tolerance it is given (None: not defined)
        self.run_info: dict[str, Any] = {}  # the run record's content once the run has ended
        self._initialized: set[str] = set()
        self._info: dict[str, Any] = {}
        self.wall_start = 0.0  # perf_counter() when the run started
        self._guard = NO_GUARD
        self._stop = StopRequest()
        plan = plan_run(self.system, self.settings)  # the settings checked before anything is loaded
        self.start_time, self.stop_time, self.step_size = plan.start_time, plan.stop_time, plan.step_size
        self.algorithm_name, self.n_steps, self.decimation = plan.algorithm, plan.n_steps, plan.decimation
        self.last_step = plan.last_step

    # ------------------------------------------------------------------------------------ set-up
    def _log(self, component: str, status: int, category: str, text: str) -> None:
        for obs in self.observers:
            obs.log(component, status, category, text)

    def load(self) -> None:
        """Check and extract each FMU file once; resolve the wiring; instantiate one instance per component."""
        by_path: dict[Path, FmuArchive] = dict(self._shared_archives)
        for name, component in self.system.components.items():
            key = component.source.resolve()
            if key not in by_path:
                by_path[key] = FmuArchive(component.source, component=name, lenient=self.settings.lenient)
                for text in by_path[key].warnings:
                    self._warn(text)
            self.archives[name] = by_path[key]
            self.tolerances[name] = self._tolerance(name)
        self._check_short_step()
        self.wiring = resolve(self.system, self.archives, self.overrides, strict=self.settings.strict)
        arrays_told: set[tuple[str, str]] = set()
        for component, variable in self.wiring.open_inputs:
            var = self.archives[component].variables[variable]
            array = getattr(var, "array", None)
            if array is not None:  # an array's elements in one line: "input b.v_in[1], ... (3 of 3 elements)"
                if (component, array.name) in arrays_told:
                    continue
                arrays_told.add((component, array.name))
                elements = [v for c, v in self.wiring.open_inputs if c == component and v.startswith(array.name + "[")]
                self._warn(f"input {component}.{array.name}: {len(elements)} of its elements are neither "
                           f"connected nor given a value ({elements[0]} ...): they keep their start values "
                           f"{array.start!r}")  # fmt: skip
                continue
            self._warn(f"input {component}.{variable} is neither connected nor given a value: it keeps its start "
                       f"value {var.start!r}")  # fmt: skip
        for name in self.system.components:
            self.instances[name] = open_instance(self.archives[name], name, log_sink=self._log, guard=self._guard)

    def _tolerance(self, name: str) -> float | None:
        """The relative tolerance of a component as fmpy chooses it: the run's, else the FMU's
        DefaultExperiment tolerance, else none (toleranceDefined false)."""
        if self.settings.tolerance is not None:
            return float(self.settings.tolerance)
        archive = self.archives[name]
        default = archive.md.defaultExperiment
        text = getattr(default, "tolerance", None) if default is not None else None
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not 0 < value < math.inf:
            raise CosimError(f"DefaultExperiment tolerance {text!r} is not a positive number", file=str(archive.path),
                             component=name)  # fmt: skip
        return value

    def _check_short_step(self) -> None:
        """A final short step needs FMUs that can take a step of another size: refuse, before any step, a
        run with one that says it cannot (canHandleVariableCommunicationStepSize false)."""
        if self.last_step == self.step_size:
            return
        for name, archive in self.archives.items():
            if not archive.md.coSimulation.canHandleVariableCommunicationStepSize:
                raise CosimError(
                    f"{archive.path.name} cannot take the final short step of {self.last_step:.6g} s "
                    f"(canHandleVariableCommunicationStepSize is false): the interval [{self.start_time}, "
                    f"{self.stop_time}] is not a whole multiple of the step {self.step_size!r} s",
                    file=str(self.system.path),
                    component=name,
                )

    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        log.warning("%s: %s", self.system.path, text)

    def _select(self, patterns: Sequence[str], who: str = "") -> tuple[list[tuple[str, str]], list[str]]:
        """The (component, variable) pairs ``patterns`` record, and their types; ``who``: the observer that
        asks (for the error), or "" for the run's own (``RunSettings.record``)."""
        variables = {name: self.archives[name].scalars for name in self.system.components}
        chosen, unmatched = select_columns(variables, patterns)
        if unmatched:
            raise CosimError(f"{who}recorded variable pattern(s) match no variable: "
                             f"{unmatched_text(variables, unmatched)}", file=str(self.system.path))  # fmt: skip
        refused = unrecordable(chosen)
        if refused:
            raise CosimError(who + refused, file=str(self.system.path))
        return [(c, v.name) for c, v in chosen], [v.type for _, v in chosen]

    def _record_columns(self) -> list[tuple[str, str]]:
        record, self.column_types = self._select(self.settings.record)
        return record

    def _observer_columns(self, record: list[tuple[str, str]]) -> list[tuple[list[tuple[str, str]], list[str]]]:
        """Each observer's columns and their types: the run's ``record`` unless it names its own variables."""
        chosen: dict[tuple[str, ...], tuple[list[tuple[str, str]], list[str]]] = {}
        out = []
        for obs in self.observers:
            patterns = getattr(obs, "variables", None)
            if patterns is None:
                out.append((record, self.column_types))
                continue
            key = tuple(patterns)
            if key not in chosen:
                chosen[key] = self._select(key, f"observer {type(obs).__name__}: ")
            out.append(chosen[key])
        return out

    def apply_parameters(self) -> None:
        """Set every parameter and start value (after fmi2SetupExperiment, before initialization mode)."""
        for name, values in self.wiring.parameters.items():
            inst = self.instances[name]
            for var_name, value in values.items():
                try:
                    inst.set_value(var_name, value.value)
                except FmuCallError as exc:
                    raise ParameterError(
                        f"the FMU rejected {var_name} = {value.value!r}: {exc.message}",
                        file=value.file,
                        line=value.line,
                        component=name,
                        variable=var_name,
                    ) from None

    def check_parameters_held(self) -> None:
        """Read back every value set before initialization: an FMU that dropped one (as one that resets its
        parameters in fmi2SetupExperiment does with a master that sets them earlier) is an error."""
        connected = {(link.dst, link.dst_var) for link in self.wiring.links}
        for name, values in self.wiring.parameters.items():
            names = [v for v in values if (name, v) not in connected]
            if not names:
                continue
            held = self.instances[name].get_values(names)
            for var_name, now in zip(names, held, strict=True):
                value = values[var_name]
                if not _same(now, value.value):
                    raise ParameterError(
                        f"{var_name} was set to {value.value!r} but the FMU holds {now!r} after initialization: "
                        "it ignored or changed the value",
                        file=value.file,
                        line=value.line,
                        component=name,
                        variable=var_name,
                    )

    def initialize(self, algorithm) -> None:
        for inst in self.instances.values():
            inst.time = self.start_time
            inst.setup_experiment(self.start_time, self.stop_time, self.tolerances.get(inst.name))
        self.apply_parameters()
        for inst in self.instances.values():
            inst.enter_initialization_mode()
            self._initialized.add(inst.name)
        algorithm.initialize(self.start_time)  # initial values reach the inputs inside initialization mode
        for inst in self.instances.values():
            inst.exit_initialization_mode()
        self.check_parameters_held()
        self._check_stop()

    # --------------------------------------------------------------------------------------- run
    def info(self) -> dict[str, Any]:
        """What ran: the first part of the run record (:func:`orchestrator.run_record.what_ran`)."""
        return what_ran(self)

    def _status(self, state: str, error: CosimError | None) -> dict[str, Any]:
        return how_it_ended(self, state, error, self._stop.name)

    def _interrupted(self) -> InterruptedRun:
        number = self._stop.signum or signal.SIGINT
        return InterruptedRun(f"interrupted by {signal.Signals(number).name}", time=self.time_reached,
                              file=str(self.system.path), signal=number)  # fmt: skip

    def _check_stop(self) -> None:
        if self._stop.signum:
            raise KeyboardInterrupt

    def run(self) -> RunResult:
        """Run to the stop time (or until an FMU ends the run); on failure raise the CosimError after saving
        everything."""
        self.wall_start = _time.perf_counter()
        error: CosimError | None = None
        unexpected: Exception | None = None
        state = "running"
        info: dict[str, Any] = {}
        algorithm = None
        s = self.settings
        watchdog = None
        if s.step_timeout is not None:
            watchdog = Watchdog(s.step_timeout, self._abandon)
            self._guard = watchdog
            watchdog.start()
        with self._stop:
            try:
                self.load()
                self._check_stop()
                record = self._record_columns()
                self.columns = [f"{c}.{v}" for c, v in record]
                selections = self._observer_columns(record)
                union = list(dict.fromkeys([*record, *(cv for columns, _ in selections for cv in columns)]))
                algorithm = make_algorithm(self.algorithm_name, decimation=self.decimation, step_size=self.step_size,
                                           watchdog=watchdog)  # fmt: skip
                algorithm.setup(self.wiring, self.instances, union, str(self.system.path))
                self._sample = self._sampler(algorithm, [columns for columns, _ in selections])
                info = self._info = self.info()
                info["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
                for obs, (columns, kinds) in zip(self.observers, selections, strict=True):
                    if columns is record:
                        obs.start(self.columns, info)
                    else:  # its own columns: run.json's info, with them
                        names = [f"{c}.{v}" for c, v in columns]
                        obs.start(names, {**info, "columns": names, "column_types": kinds})
                self.initialize(algorithm)
                self._loop(algorithm)
                state = "terminated" if self.terminated else "completed"
            except (CosimError, StepTimeoutInterrupt) as exc:
                state = "failed"
                if self._stop.signum and (watchdog is None or watchdog.fired is None):
                    # The second signal landed inside an FMU's Python code, which reported it as a failure
                    state, error = "interrupted", self._interrupted()
                elif watchdog is not None and watchdog.fired is not None:
                    error = watchdog.fired  # what a call that overran made the FMU or the master say after it
                elif isinstance(exc, CosimError):
                    error = exc
                else:  # the watchdog's interrupt, raised after the call had come back
                    error = CosimError("an FMI call exceeded the wall-clock limit", time=self.time_reached,
                                       file=str(self.system.path))  # fmt: skip
            except KeyboardInterrupt:
                state, error = "interrupted", self._interrupted()
            except Exception as exc:  # a bug of ours or of an observer: record it, then let it propagate
                state, unexpected = "failed", exc
                error = CosimError(f"internal error: {type(exc).__name__}: {exc}", time=self.time_reached,
                                   file=str(self.system.path))  # fmt: skip
            finally:
                status = self._status(state, error)
                for obs in self.observers:
                    try:
                        obs.finish(status)
                    except Exception as exc:  # a failing recorder must not hide the run's own error
                        text = exc.describe() if isinstance(exc, CosimError) else f"{type(exc).__name__}: {exc}"
                        if error is None:
                            state = status["status"] = "failed"
                            error = exc if isinstance(exc, CosimError) else CosimError(
                                f"recording failed: {text}", file=str(self.system.path))  # fmt: skip
                            status["error"] = error.as_dict()
                        else:
                            status["notes"].append(f"{type(obs).__name__} could not finish: {text}")
                self.close()
                if watchdog is not None:
                    watchdog.stop()
                self.run_info = {**(info or {"system": str(self.system.path)}), **status}
        summary = RunResult(state, self.steps, self.time_reached, status["wall_time_s"], error, self.run_info,
                            self.columns)  # fmt: skip
        if unexpected is not None:
            raise unexpected
        if error is not None:
            raise error
        return summary

    def _sampler(self, algorithm, selections: Sequence[list[tuple[str, str]]]):
        """``sample(n, t)``: every observer samples its row at point n, time t. One row fetch per distinct set
        of columns, filled once per sample; the common case (every observer records the run's columns) is one
        row, filled once and handed to each."""
        fetches: dict[tuple[tuple[str, str], ...], int] = {}
        for columns in selections:
            fetches.setdefault(tuple(columns), len(fetches))
        fills = [algorithm.row_fetch(list(columns)).fill for columns in fetches]
        samplers = [obs.sample for obs in self.observers]
        if len(fills) == 1:
            fill = fills[0]

            def sample(n: int, t: float) -> None:
                row = fill()
                for observe in samplers:
                    observe(n, t, row)

            return sample
        pairs = [(observe, fetches[tuple(columns)]) for observe, columns in zip(samplers, selections, strict=True)]

        def sample_each(n: int, t: float) -> None:
            rows = [fill() for fill in fills]
            for observe, k in pairs:
                observe(n, t, rows[k])

        return sample_each

    def _loop(self, algorithm) -> None:
        t0, h, n_steps = self.start_time, self.step_size, self.n_steps
        s = self.settings
        every = s.record_every
        instances = [self.instances[c] for c in self.wiring.components]
        step, no_retry = algorithm, "retrying is off (on_discard = 'stop')"
        if s.on_discard == "retry":
            no_retry = RetryOnDiscard.possible(instances)
            if no_retry is None:
                step = RetryOnDiscard(algorithm, instances, s.checkpoint_every, s.max_halvings)
                self.retries = step.retries
        do_step = step.do_step
        sample = self._sample
        stop = self._stop
        step.start(t0)
        self.time_reached = t0
        sample(0, t0)
        sampled = 0
        last, last_n, stop_time = self.last_step, n_steps - 1, self.stop_time
        t = t0
        try:
            for n in range(n_steps):
                if stop.signum:
                    break
                # The grid point t0 + (n+1) h (never a running sum); the last one is the stop time itself.
                if n != last_n:
                    t_next, h_n = t0 + (n + 1) * h, h
                else:
                    t_next, h_n = stop_time, last
                taken = do_step(t, h_n, t_next)
                if taken != h_n:  # a refusal, or a step the algorithm took only part of
                    taken = self._rest_of_step(do_step, t, taken, h_n, t_next)
                    if taken.__class__ is StepRefused:
                        self._refused(taken, no_retry)
                        if taken.completed:  # the stopping FMU reached t_next: a last row there
                            self.steps = n + 1
                            self.time_reached = t_next
                            sample(n + 1, t_next)
                        return
                t = t_next
                self.steps = n + 1
                self.time_reached = t_next
                if (n + 1) % every == 0 or n + 1 == n_steps:
                    sampled = n + 1
                    sample(n + 1, t_next)
            if stop.signum:
                if sampled != self.steps:  # the last step reached is recorded, whatever record_every says
                    sample(self.steps, self.time_reached)
                raise KeyboardInterrupt
        finally:
            if step is not algorithm:
                step.close()

    def _rest_of_step(self, do_step, t: float, taken, asked: float, t_next: float):
        """After a step the algorithm took only part of (it returned less than asked), step on from where it got
        to ``t_next``: the clock follows the steps it takes. The refusal that stopped it, or the last step."""
        while taken.__class__ is not StepRefused and taken < asked:
            t = self.time_reached = t + taken
            asked = t_next - t
            if asked <= 0.0:
                break
            taken = do_step(t, asked, t_next)
        return taken

    def _refused(self, refused: StepRefused, no_retry: str) -> None:
        inst = refused.instance
        if refused.terminated:
            # The FMU asks to end the run (FMI 2.0 fmi2Terminated): a clean end at the last completed point.
            self.terminated = {
                "component": inst.name,
                "time": refused.time,
                "last_successful_time": refused.last_successful_time,
                "message": inst.recent_messages().removeprefix(": ") or None,
            }
            return
        raise discard_error(
            inst, refused.time, "(the FMU could not complete the step) and the step cannot be retried: "
            f"{no_retry}" + inst.recent_messages(),
        )  # fmt: skip

    def _abandon(self, error: CosimError) -> None:
        """From the watchdog: an FMU is stuck in native code. Save what was recorded, say so, end the process."""
        error.message += "; the FMU was stuck in native code, so the process ended without freeing it"
        error.args = (error.describe(),)
        status = self._status("failed", error)
        for obs in self.observers:
            try:
                obs.finish(status)
            except Exception as exc:
                print(f"warning: observer {type(obs).__name__} failed to finish: {exc}", file=sys.stderr)
        self._close_archives()
        print(f"error: {error}", file=sys.stderr, flush=True)
        os._exit(EXIT_STUCK)

    def close(self) -> None:
        """Terminate every initialized instance, free every instance, remove extracted FMUs. Safe to call twice."""
        for name, inst in self.instances.items():
            if inst.freed:
                continue
            if name in self._initialized and not inst.fatal:
                try:
                    inst.terminate()
                except CosimError:
                    pass  # the run's own outcome is already decided; freeing comes next either way
            inst.free()
        self._close_archives()

    def _close_archives(self) -> None:
        """Remove the extracted FMUs of the archives this execution opened (not those the caller shared)."""
        shared = {id(a) for a in self._shared_archives.values()}
        for archive in set(self.archives.values()):
            if id(archive) not in shared:
                archive.close()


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
) -> RunResult:
    """Run a system once and say how it went: the one "run one task" of every caller (a command, a worker
    process of an application's matrix of runs, a sweep sample).

    Parameters come from ``parameter_sets`` (SSV files, later ones win), then ``parameters``
    (``{"controller.alpha1_x": 1.0}``), then ``overrides`` (already typed values). ``keep``: the recorded
    values in :attr:`RunResult.results`; ``out_dir``: results.csv, run.json and fmu.log there
    (:func:`~orchestrator.observers.output_observers`). A :class:`CosimError` (a bad file, a rejected
    parameter, an FMU that fails, a run that diverges) is returned in the outcome, with everything recorded
    up to it; anything else (a bug) propagates.
    """
    t0 = _time.perf_counter()
    memory = MemoryRecorder() if keep else None
    out = Path(out_dir) if out_dir is not None else None
    try:
        values = parameter_overrides(parameter_sets, parameters)
        values.update(overrides or {})
        execution = Execution(system, settings, values, (), parameter_sets, archives=archives)
    except CosimError as exc:
        return RunResult("failed", 0, None, _time.perf_counter() - t0, exc)
    composed: list[Observer] = [*([memory] if memory else []), *(output_observers(out, csv_process) if out else [])]
    if progress:
        composed.append(ProgressBar(execution.n_steps, label=execution.system.name))
    execution.observers = [*composed, *observers]
    try:
        summary = execution.run()
        status, error = summary.status, None
    except CosimError as exc:
        status, error = ("interrupted" if isinstance(exc, InterruptedRun) else "failed"), exc
    return RunResult(
        status,
        execution.steps,
        execution.time_reached,
        _time.perf_counter() - t0,
        error,
        execution.run_info,
        execution.columns,
        memory.result() if memory is not None else None,
        out,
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
    strict: bool = False,
    component_steps: Mapping[str, float] | None = None,
    tolerance: float | None = None,
    lenient: bool = False,
):
    """Run a system and return its recorded results as a structured numpy array (and write them to
    ``out_dir`` when given); raise the run's :class:`CosimError` if it failed. Parameters: SSV files, then
    ``parameters`` (``{"controller.alpha1_x": 1.0}``); ``component_steps``: components that step slower
    (``{"controller": 0.05}``, whole multiples of the step); ``tolerance``: the relative tolerance every FMU
    is given (default: its DefaultExperiment's, as fmpy); ``lenient``: accept the model description slips whose
    meaning is clear, with a warning each."""
    settings = RunSettings(start_time=start_time, stop_time=stop_time, step_size=step_size, algorithm=algorithm,
                           record=tuple(record), record_every=record_every, strict=strict,
                           component_steps=component_steps, tolerance=tolerance,
                           lenient=lenient)  # fmt: skip
    run = run_system(system, settings=settings, parameter_sets=parameter_sets, parameters=parameters,
                     out_dir=out_dir, observers=observers, progress=progress)  # fmt: skip
    if run.error is not None:
        raise run.error
    return run.results
