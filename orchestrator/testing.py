"""Unit tests of one FMU in your own pytest: drive it with input time series, read its outputs, save and
restore its state, and compare its results with a reference CSV within tolerances (docs/TESTING_FMUS.md).

Any FMI 2.0 or 3.0 co-simulation FMU, whoever made it: the archive is checked as untrusted input and
instantiated through the engine's own FMI layer (:func:`~orchestrator.fmu.open_instance`: an
:class:`~orchestrator.fmu.FmuInstance` or :class:`~orchestrator.fmu.Fmi3Instance`), so a failing call raises an
:class:`~orchestrator.errors.FmuCallError` in the FMU's own words, naming the variable and the time::

    from orchestrator.testing import FmuUnderTest, assert_matches_reference

    def test_the_received_gain_block():
        with FmuUnderTest("received/Gain.fmu", parameters={"k": 2.0}) as fmu:
            result = fmu.simulate(1.0, 0.01, inputs={"u": ([0.0, 1.0], [0.0, 1.0])})
            assert result["y"][-1] == 2.0
        assert_matches_reference(result, "received/Gain_ref.csv", rtol=1e-6, atol=1e-9)

Results are structured numpy arrays with a ``time`` field and one field per variable, by its bare FMU name
(as fmpy's ``simulate_fmu`` gives them, and as its CSV files name their columns).

Communication points are t_n = t0 + n h, never a running sum; at each point the inputs of t_n are set
first, then the outputs are read, then the FMU steps: an output with direct feedthrough is recorded as
y(t_n) = f(u(t_n)), as the engine's Gauss-Seidel exchange sees it. (fmpy's ``simulate_fmu`` records after
each step, before it sets the next inputs, so its feedthrough outputs at t_n+1 show the inputs of t_n.)
Real inputs are interpolated linearly between their samples and held constant before the first and after
the last; Integer, Enumeration, Boolean and String inputs hold the last sample at or before t.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CosimError, did_you_mean
from .fmu import FmuArchive, open_instance
from .observers import structured
from .status import DISCARD

__all__ = [
    "FmuUnderTest",
    "Mismatch",
    "Snapshot",
    "assert_matches_reference",
    "compare_with_reference",
    "read_csv",
    "write_csv",
]

InputSignal = Any
"""One input's signal: a constant, a callable ``f(t)``, or a pair ``(times, values)`` of sequences."""


@dataclass
class Snapshot:
    """A saved FMU state (:meth:`FmuUnderTest.get_state`) with the driver's clock at that moment."""

    state: Any
    start: float
    steps: int
    step_size: float | None
    freed: bool = False


class FmuUnderTest:
    """One instance of one FMU, driven step by step or over a time span, for unit tests.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    parameters : mapping, optional
        Values set after ``fmi2SetupExperiment`` and before initialization (parameters, start values of
        inputs), by variable name; an Enumeration takes an item's name or number.
    start_time : float
        t0 of the experiment [s].
    stop_time : float, optional
        Passed to ``fmi2SetupExperiment`` (default: none defined).
    instance_name : str
        The instance name the FMU is given and the errors name.
    tolerance : float, optional
        The relative tolerance passed to ``fmi2SetupExperiment`` (``fmi3EnterInitializationMode``); default:
        the FMU's DefaultExperiment tolerance, or none defined, as ``auv-cosim run`` and fmpy.
    lenient : bool
        Accept the model description slips whose meaning is clear, with a warning each
        (``self.archive.warnings``), as ``auv-cosim run --lenient``.
    """

    def __init__(
        self,
        path: str | Path,
        parameters: Mapping[str, Any] | None = None,
        start_time: float = 0.0,
        stop_time: float | None = None,
        instance_name: str = "fmu",
        tolerance: float | None = None,
        lenient: bool = False,
    ) -> None:
        self.path = Path(path)
        self.parameters = dict(parameters or {})
        self.start_time = float(start_time)
        self.stop_time = stop_time
        self.messages: list[tuple[int, str, str]] = []  # (status, category, text) of everything it logged
        self.archive = FmuArchive(self.path, component=instance_name, lenient=lenient)
        default = self.archive.md.defaultExperiment
        if tolerance is None and default is not None and default.tolerance is not None:
            tolerance = float(default.tolerance)
        self.tolerance = tolerance
        self._snapshots: list[Snapshot] = []
        try:
            self.variables = self.archive.variables
            for name in self.parameters:
                self._variable(name)
            self.instance = open_instance(self.archive, instance_name, log_sink=self._log)
        except BaseException:
            self.archive.close()
            raise
        self.initialized = False
        self._t0 = self.start_time  # communication points are _t0 + _n * _h
        self._n = 0
        self._h: float | None = None

    # ------------------------------------------------------------------------------------ basics
    def _log(self, component: str, status: int, category: str, text: str) -> None:
        self.messages.append((status, category, text))

    @property
    def log_text(self) -> str:
        """Every message the FMU logged, one per line."""
        return "\n".join(text for _, _, text in self.messages)

    def _variable(self, name: str):
        var = self.variables.get(name)
        if var is None:
            raise CosimError(f"{self.path.name} has no variable {name!r}" + did_you_mean(name, self.variables),
                             file=self.path, variable=name)  # fmt: skip
        return var

    @property
    def inputs(self) -> list[str]:
        return [v.name for v in self.archive.md.modelVariables if v.causality == "input"]

    @property
    def outputs(self) -> list[str]:
        return [v.name for v in self.archive.md.modelVariables if v.causality == "output"]

    @property
    def time(self) -> float:
        """The current communication point."""
        return self._t0 + self._n * (self._h or 0.0)

    # --------------------------------------------------------------------------------- lifecycle
    def initialize(self, inputs: Mapping[str, InputSignal] | None = None) -> None:
        """``fmi2SetupExperiment``, the parameters (and ``inputs`` at t0), initialization mode and out of it.
        Done by the first :meth:`step`, :meth:`get` or :meth:`simulate` if not called."""
        if self.initialized:
            raise CosimError("the FMU is initialized already", file=self.path, component=self.instance.name)
        inst = self.instance
        inst.time = self.start_time
        inst.setup_experiment(self.start_time, self.stop_time, self.tolerance)
        self.set(**self.parameters)
        if inputs:
            self.set_inputs(inputs, self.start_time)
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        self.initialized = True

    def _ready(self) -> None:
        if not self.initialized:
            self.initialize()

    def set(self, **values: Any) -> None:
        """Set variables by name (``fmu.set(k=2.0, mode="Option 2")``)."""
        for name, value in values.items():
            var = self._variable(name)
            if var.type == "Enumeration" and isinstance(value, str):
                value = self.archive.enumeration_value(name, value)
            try:
                self.instance.set_value(name, value)
            except ValueError as exc:
                raise CosimError(f"{name} = {value!r}: {exc}", file=self.path, component=self.instance.name,
                                 variable=name) from None  # fmt: skip

    def set_inputs(self, inputs: Mapping[str, InputSignal], t: float) -> None:
        """Every input of ``inputs`` at its value at time ``t`` (see the module's interpolation rules)."""
        self.set(**{name: _value_at(_series(signal, self._variable(name).type), t) for name, signal in inputs.items()})

    def get(self, *names: str) -> Any:
        """The current value of one variable, or a tuple of several."""
        self._ready()
        for name in names:
            self._variable(name)
        values = self.instance.get_values(list(names))
        return values[0] if len(names) == 1 else tuple(values)

    def __getitem__(self, name: str) -> Any:
        return self.get(name)

    def step(self, h: float) -> bool:
        """One ``fmi2DoStep`` from the current point by ``h``; False if the FMU discarded it (then
        :attr:`terminated` says whether it asks to end the simulation)."""
        self._ready()
        if h != self._h:  # a new step size: count from here, so that t stays t0 + n h exactly
            self._t0, self._n, self._h = self.time, 0, float(h)
        status = self.instance.do_step(self._t0 + self._n * self._h, self._h)
        if status == DISCARD:
            return False
        self._n += 1
        return True

    @property
    def terminated(self) -> bool:
        """Whether the FMU asks to end the simulation (fmi2Terminated)."""
        return self.instance.terminated()

    def simulate(
        self,
        stop_time: float,
        step_size: float,
        inputs: Mapping[str, InputSignal] | np.ndarray | None = None,
        outputs: Sequence[str] | None = None,
    ) -> np.ndarray:
        """Step from the current point to ``stop_time`` by ``step_size``, setting ``inputs`` and recording
        ``outputs`` (default: every output) at every communication point, both ends included.

        ``inputs`` maps input names to signals, or is a structured array with a ``time`` field and a field
        per input (fmpy's convention). Returns a structured array: ``time`` and one field per output. A step
        the FMU discards ends the result at the last point it completed.
        """
        if isinstance(inputs, np.ndarray):
            times = inputs["time"]
            inputs = {name: (times, inputs[name]) for name in inputs.dtype.names if name != "time"}
        inputs = dict(inputs or {})
        names = list(outputs) if outputs is not None else self.outputs
        for name in [*inputs, *names]:
            self._variable(name)
        if not self.initialized:
            self.initialize(inputs)
        inputs = {name: _series(signal, self.variables[name].type) for name, signal in inputs.items()}  # once
        start = self.time
        span = stop_time - start
        n_steps = round(span / step_size)
        if span < 0 or abs(n_steps * step_size - span) > 1e-9 * max(1.0, abs(stop_time)):
            raise CosimError(f"step {step_size!r} does not divide [{start}, {stop_time}]", file=self.path)
        times, rows = [], []
        for n in range(n_steps + 1):
            t = self.time  # t0 + n h of the driver's clock, the time the FMU is at
            if inputs:
                self.set_inputs(inputs, t)
            times.append(t)
            rows.append(self.instance.get_values(names))
            if n == n_steps or not self.step(step_size):
                break
        return structured(names, [self.variables[n].type for n in names], times, rows)

    # ------------------------------------------------------------------------------------- state
    def get_state(self) -> Snapshot:
        """The FMU's state now (``fmi2GetFMUstate``) and the clock; freed by :meth:`close` at the latest."""
        self._ready()
        snapshot = Snapshot(self.instance.get_state(), self._t0, self._n, self._h)
        self._snapshots.append(snapshot)
        return snapshot

    def set_state(self, snapshot: Snapshot) -> None:
        """Back to a saved state (``fmi2SetFMUstate``), the clock included."""
        if snapshot.freed:
            raise CosimError("this snapshot has been freed", file=self.path, component=self.instance.name)
        self.instance.set_state(snapshot.state)
        self._t0, self._n, self._h = snapshot.start, snapshot.steps, snapshot.step_size

    def free_state(self, snapshot: Snapshot) -> None:
        if not snapshot.freed:
            snapshot.freed = True
            if not self.instance.fatal:
                self.instance.free_state(snapshot.state)

    # ------------------------------------------------------------------------------------- close
    def close(self) -> None:
        """Free the snapshots, terminate and free the instance (nothing after fmi2Fatal), remove the
        extracted files. Safe to call twice."""
        inst = self.instance
        if not inst.freed:
            try:
                for snapshot in self._snapshots:
                    self.free_state(snapshot)
                if self.initialized and not inst.fatal:
                    inst.terminate()
            except CosimError:
                pass  # the test's own outcome is decided; freeing comes next either way
            finally:
                inst.free()
                self.archive.close()

    def __enter__(self) -> FmuUnderTest:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class _Series:
    """An input's ``(times, values)`` pair, checked and converted once (:func:`_series`): the values as floats
    for a Real input (interpolated), as given for the others (held)."""

    times: np.ndarray
    values: Any
    real: bool


def _series(signal: InputSignal, kind: str) -> InputSignal:
    """A ``(times, values)`` pair as a checked :class:`_Series`; any other signal (or a series already
    checked) as it is."""
    if isinstance(signal, tuple) and len(signal) == 2:
        times, values = np.asarray(signal[0], dtype=float), list(signal[1])
        if len(times) != len(values) or not len(times):
            raise ValueError("an input series needs as many values as times, at least one")
        if np.any(np.diff(times) < 0):
            raise ValueError("an input series needs non-decreasing times")
        if kind == "Real":
            return _Series(times, np.asarray(values, dtype=float), True)
        return _Series(times, values, False)
    return signal


def _value_at(signal: InputSignal, t: float) -> Any:
    """The value at ``t`` of a signal whose series :func:`_series` has checked."""
    if callable(signal):
        return signal(t)
    if isinstance(signal, _Series):
        if signal.real:
            return float(np.interp(t, signal.times, signal.values))
        k = max(int(np.searchsorted(signal.times, t, side="right")) - 1, 0)
        value = signal.values[k]
        return value.item() if isinstance(value, np.generic) else value
    return signal


# ------------------------------------------------------------------------------------ references
def read_csv(path: str | Path) -> np.ndarray:
    """A CSV file with a header row (``time`` first, as fmpy, our results.csv and most tools write them;
    header names may be quoted) as a structured array: a float field per column whose cells all parse as
    numbers (``true``/``false`` as 1/0), a string field otherwise."""
    path = Path(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or not rows[0]:
        raise CosimError("empty CSV file: expected a header row", file=path)
    header, body = [h.strip() for h in rows[0]], [r for r in rows[1:] if r]
    if header[0].lower() != "time":
        raise CosimError(f"the first column is {header[0]!r}, expected 'time'", file=path)
    for k, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise CosimError(f"{len(row)} cells where the header has {len(header)}", file=path, line=k)
    columns = list(zip(*body, strict=True)) if body else [() for _ in header]
    fields, data = [], []
    for name, cells in zip(header, columns, strict=True):
        try:
            values = [_number(c) for c in cells]
            fields.append((name, np.float64))
        except ValueError:
            values = list(cells)
            fields.append((name, object))
        data.append(values)
    out = np.empty(len(body), dtype=[("time" if i == 0 else n, t) for i, (n, t) in enumerate(fields)])
    for (name, _), values in zip(out.dtype.descr, data, strict=True):
        out[name] = values
    return out


def _number(cell: str) -> float:
    text = cell.strip()
    if text.lower() in ("true", "false"):
        return float(text.lower() == "true")
    return float(text)


@dataclass
class Mismatch:
    """One column's points outside the tolerance: how many, and the worst one."""

    column: str
    points: int
    of: int
    time: float
    actual: Any
    expected: Any
    tolerance: float

    def __str__(self) -> str:
        return (f"{self.column}: {self.points} of {self.of} points outside the tolerance; worst at t = "
                f"{self.time:.9g} s: {self.actual!r}, expected {self.expected!r} "
                f"(tolerance {self.tolerance:.3g})")  # fmt: skip


def _per_column(value: float | Mapping[str, float], column: str, default: float) -> float:
    if isinstance(value, Mapping):
        return float(value.get(column, default))
    return float(value)


def compare_with_reference(
    result: np.ndarray | str | Path,
    reference: np.ndarray | str | Path,
    rtol: float | Mapping[str, float] = 1e-6,
    atol: float | Mapping[str, float] = 1e-9,
    columns: Iterable[str] | None = None,
) -> list[Mismatch]:
    """The columns of ``result`` that differ from ``reference`` (arrays, or CSV files read by
    :func:`read_csv`) by more than ``atol + rtol |expected|`` at a reference time point; an empty list if
    none does.

    ``columns``: the columns to compare (default: every reference column but ``time``; each must be in the
    result). ``rtol``/``atol``: one value, or a value per column (missing columns: 1e-6 and 1e-9). A
    numeric result column is interpolated linearly at the reference's times; a string one is taken at
    the last result point at or before each, and compared for equality. The reference's time span must lie
    within the result's.
    """
    result = read_csv(result) if not isinstance(result, np.ndarray) else result
    reference = read_csv(reference) if not isinstance(reference, np.ndarray) else reference
    names = [c for c in reference.dtype.names if c != "time"] if columns is None else list(columns)
    missing = [c for c in names if c not in result.dtype.names or c not in reference.dtype.names]
    if missing:
        have = [c for c in result.dtype.names if c != "time"]
        raise CosimError("no column " + ", ".join(f"{c!r}{did_you_mean(c, have)}" for c in missing)
                         + " in both the result and the reference")  # fmt: skip
    t_ref, t_res = np.asarray(reference["time"], float), np.asarray(result["time"], float)
    if len(t_ref) and (t_ref[0] < t_res[0] - 1e-12 or t_ref[-1] > t_res[-1] + 1e-12 * max(1.0, abs(t_res[-1]))):
        raise CosimError(f"the reference spans [{t_ref[0]:g}, {t_ref[-1]:g}] s, beyond the result's "
                         f"[{t_res[0]:g}, {t_res[-1]:g}] s")  # fmt: skip
    held = np.clip(np.searchsorted(t_res, t_ref, side="right") - 1, 0, len(t_res) - 1)
    mismatches = []
    for c in names:
        r_tol, a_tol = _per_column(rtol, c, 1e-6), _per_column(atol, c, 1e-9)
        if result.dtype[c].kind == "O" or reference.dtype[c].kind == "O":
            actual = result[c][held]
            expected = reference[c]
            bad = np.array([str(a) != str(e) for a, e in zip(actual, expected, strict=True)], dtype=bool)
            excess = bad.astype(float)
            tolerance = 0.0
        else:
            expected = np.asarray(reference[c], dtype=float)
            actual = np.interp(t_ref, t_res, np.asarray(result[c], dtype=float))
            allowed = a_tol + r_tol * np.abs(expected)
            error = np.abs(actual - expected)
            bad = ~(error <= allowed) & ~(np.isnan(actual) & np.isnan(expected))
            excess = np.where(bad, np.nan_to_num(error - allowed, nan=math.inf), 0.0)
            tolerance = float(np.max(allowed)) if len(allowed) else 0.0
        if np.any(bad):
            k = int(np.argmax(excess))
            mismatches.append(Mismatch(c, int(np.count_nonzero(bad)), len(bad), float(t_ref[k]),
                                       _plain(actual[k]), _plain(expected[k]), tolerance))  # fmt: skip
    return mismatches


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def assert_matches_reference(
    result: np.ndarray | str | Path,
    reference: np.ndarray | str | Path,
    rtol: float | Mapping[str, float] = 1e-6,
    atol: float | Mapping[str, float] = 1e-9,
    columns: Iterable[str] | None = None,
) -> None:
    """Raise AssertionError, one line per differing column, unless ``result`` matches ``reference``
    (:func:`compare_with_reference`)."""
    mismatches = compare_with_reference(result, reference, rtol, atol, columns)
    if mismatches:
        source = f" ({reference})" if not isinstance(reference, np.ndarray) else ""
        raise AssertionError(f"the result differs from the reference{source}:\n" + "\n".join(map(str, mismatches)))


def write_csv(result: np.ndarray, path: str | Path) -> Path:
    """A result as a CSV file that :func:`read_csv` reads back bit for bit (floats by ``repr``): a
    reference to keep beside the test, once its values have been checked."""
    path = Path(path)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(result.dtype.names)
        for row in result:
            writer.writerow([repr(float(v)) if isinstance(v, float | np.floating) else _csv_cell(v) for v in row])
    return path


def _csv_cell(value: Any) -> str:
    value = _plain(value)
    if isinstance(value, bool):
        return "1" if value else "0"
    return str(value)
