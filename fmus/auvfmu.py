"""Common adapter between pythonfmu and the FMI-free ``auv_core``: the base class of every auv-cosim FMU.

Bundled into each FMU as the top-level module ``auvfmu`` beside ``auv_core`` and the FMU's own slave
script. It keeps what pythonfmu 0.7 leaves out or gets wrong for our use:

* ``ModelStructure`` with real output dependencies (pythonfmu declares none, which means "depends on
  every input"), and ``InitialUnknowns``;
* full-precision ``start`` values (pythonfmu writes 16 significant digits, which does not round-trip);
* FMU state that includes the model's hidden state (pythonfmu saves only registered variables);
* a clock check of the communication point, clear errors naming the FMU, instance, variable and time,
  each logged as one line (category ``logStatusError``) before the exception leaves the slave;
* units (``UnitDefinitions``, a ``unit`` on every Real, ``deg`` display units for angles) and min/max
  bounds of parameters, all from ``auv_core`` (``names``, the parameter rules);
* a check that the ``auv_core`` already imported in this process is the same code as the bundled one
  (pythonfmu imports bundled modules by name, so the first FMU loaded in a process wins).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import math
import re
import sys
import traceback
from operator import itemgetter
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from auv_core.names import DISPLAY_UNITS, NO_SINGLE_UNIT, base_units

BUNDLED_MODULES = ("auv_core", "auvfmu")
"""Modules every FMU bundles under these exact names (besides its own uniquely named slave script)."""


def tree_digest(root: Path) -> str:
    """SHA-256 over the source and data files of a package directory (or one module file)."""
    root = Path(root)
    files = (
        [root]
        if root.is_file()
        else sorted(
            p for p in root.rglob("*") if p.is_file() and p.suffix in (".py", ".toml") and "__pycache__" not in p.parts
        )
    )
    h = hashlib.sha256()
    for path in files:
        rel = path.name if root.is_file() else path.relative_to(root).as_posix()
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _module_root(module: Any) -> Path | None:
    file = getattr(module, "__file__", None)
    if file is None:
        return None
    return Path(file).parent if Path(file).name == "__init__.py" else Path(file)


# Digests of the bundled modules as this process first imported them, taken while their files exist
# (an importer may delete an FMU's extraction folder once the instance is freed).
_LOADED_DIGESTS: dict[str, tuple[Path, str]] = {}


def _check_bundle_consistency(resources: str | None) -> None:
    """Fail if a module we bundle was already imported in this process from different code."""
    if not resources:
        return
    res = Path(resources)
    for name in BUNDLED_MODULES:
        module = sys.modules.get(name)
        root = _module_root(module) if module is not None else None
        if root is None:
            continue
        if name not in _LOADED_DIGESTS:
            _LOADED_DIGESTS[name] = (root, tree_digest(root))
        loaded, loaded_digest = _LOADED_DIGESTS[name]
        bundled = res / name if (res / name).is_dir() else res / f"{name}.py"
        if not bundled.exists() or loaded.resolve() == bundled.resolve():
            continue
        if tree_digest(bundled) != loaded_digest:
            raise ImportError(
                f"this process already imported module {name!r} from {loaded}, which differs from the copy "
                f"bundled in {bundled}: FMUs built from different auv-cosim sources cannot share one "
                "process (pythonfmu imports bundled modules by name); rebuild them together with `auv-cosim build`"
            )


def _xml_double(value: float) -> str:
    """A float as xs:double text that reads back exactly (repr, but INF/-INF/NaN as XML Schema spells them)."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


_UNIT_IN_DESCRIPTION = re.compile(r"\s*\[([^\]]*)\]$")


def _described(name: str, description: str, kind: type, unit: str | None) -> str | None:
    """The description with its unit in brackets (appended; one already there must be the declared unit,
    ``-`` for a pure number)."""
    written = "-" if unit == "1" or (kind is int and not unit) else unit or ""
    match = _UNIT_IN_DESCRIPTION.search(description)
    if match is not None:
        if match.group(1) != written:
            raise ValueError(f"variable {name}: its description says [{match.group(1)}], its unit is {unit!r}")
        return description
    if not written:
        return description or None
    return f"{description} [{written}]" if description else f"[{written}]"


def _type_attributes(name: str, kind: type, start: Any, unit: str | None, bounds: tuple[Any, Any]) -> dict[str, str]:
    """unit, displayUnit, min and max of a variable's type element, checked against its type and start."""
    attributes: dict[str, str] = {}
    if kind is float:
        if unit is None:
            raise ValueError(f"Real variable {name} declares no unit (names.NO_SINGLE_UNIT if it has none)")
        if unit != NO_SINGLE_UNIT:
            base_units(unit)  # a unit the UnitDefinitions can state
            attributes["unit"] = unit
            if unit in DISPLAY_UNITS:
                attributes["displayUnit"] = DISPLAY_UNITS[unit][0]
    elif unit is not None:
        raise ValueError(f"variable {name}: only a Real has a unit in FMI 2.0, not a {kind.__name__}")
    low, high = bounds
    if (low is not None or high is not None) and kind not in (float, int):
        raise ValueError(f"variable {name}: only a Real or an Integer has bounds")
    if (low is not None and start < low) or (high is not None and start > high):
        raise ValueError(f"variable {name}: start value {start!r} lies outside [{low}, {high}]")
    for key, bound in (("min", low), ("max", high)):
        if bound is not None:
            attributes[key] = _xml_double(float(bound)) if kind is float else str(int(bound))
    return attributes


class FmuError(RuntimeError):
    """An error inside one of our FMUs: ``detail`` says what (naming the variable), ``where`` the FMU, the
    instance and the time."""

    def __init__(self, where: str, detail: Any) -> None:
        self.where = where
        self.detail = " ".join(str(detail).split())  # one line
        super().__init__(f"{where}: {self.detail}")


ERROR_CATEGORY = "logStatusError"
"""The log category of the one-line message every error of our FMUs is logged with (status fmi2Error)."""
ERROR_FORMAT = re.compile(
    r"^(?P<model>\S+) instance '(?P<instance>.*?)'(?: at t = (?P<time>\S+) s)?: (?P<function>fmi2\w+): (?P<detail>.*)$"
)
"""How that message reads: ``<model> instance '<instance>' at t = <time> s: <fmi2 function>: <detail>``, the
detail being the core's message (e.g. ``parameter m0 = -1.0 must be > 0``). The same shape as the errors of
the C FMUs and of the FMUs' FMI library (which omits the time)."""


def _reported(function: str):
    """Decorate an FMI callback: an exception leaving it is first logged as one line (see ERROR_FORMAT).
    (The three callbacks of every step, get_real, set_real and do_step, do the same inline, without the
    wrapper's Python frame.)"""

    def decorate(method):
        @functools.wraps(method)
        def call(self, *args):
            try:
                return method(self, *args)
            except BaseException as exc:
                self._report(function, exc)
                raise

        return call

    return decorate


def _block(vrs) -> slice | None:
    """The slice of the value table that the value references ``vrs`` are when they are consecutive (one
    slice reads or writes them all), else None (also for none at all)."""
    n = len(vrs)
    return slice(vrs[0], vrs[0] + n) if n and list(vrs) == list(range(vrs[0], vrs[0] + n)) else None


class Group(list):
    """Value references of variables a slave reads or writes together (:meth:`AuvSlave.group`), with the
    slice of the value table they are, when they are consecutive (``block``), found once at declaration."""

    __slots__ = ("block", "n")

    def __init__(self, vrs) -> None:
        super().__init__(vrs)
        self.n = len(self)
        self.block = _block(self)


# pythonfmu 0.7's findClass re-executes the slave script in the script module's globals at every
# fmi2Instantiate, then releases a reference to those globals that it never took (a Py_DECREF of the
# borrowed result of PyModule_GetDict). A script whose module holds few references to its own globals
# has them freed after a few instances, and the process then runs on freed memory. Each execution of a
# slave class statement (at import and at every re-execution) leaves one reference here to balance it.
_PYTHONFMU_GLOBALS_GUARD: list[dict] = []


class AuvSlave(Fmi2Slave):
    """Base of the auv-cosim FMUs: declared variables in one value table, state, structure, errors.

    A subclass declares its variables in ``__init__`` with :meth:`parameter`, :meth:`input` and
    :meth:`output`, builds its model from parameter values in :meth:`initialize_model`, advances it in
    :meth:`advance` and writes outputs with :meth:`write`. Outputs listed with ``depends_on`` are direct
    feedthrough of those inputs and are recomputed by :meth:`update_feedthrough` when an input changed.
    """

    author = "auv-cosim"
    license = "MIT"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _PYTHONFMU_GLOBALS_GUARD.append(vars(module))

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        _check_bundle_consistency(self.resources)
        self.values: list[Any] = []
        self._attributes: dict[int, dict[str, str]] = {}  # vr -> unit, displayUnit, min, max of its type element
        self._names: dict[str, int] = {}
        self._types: list[type] = []
        self._starts: dict[int, Any] = {}
        self._dependencies: dict[int, tuple[int, ...]] = {}
        self._real_vrs: set[int] = set()
        self._int_vrs: set[int] = set()
        self._bool_vrs: set[int] = set()
        self._str_vrs: set[int] = set()
        self._param_vrs: list[int] = []
        self._fixed_vrs: set[int] = set()
        self._input_vrs: set[int] = set()
        self._feedthrough = False
        self._stale = True  # outputs must be recomputed from the inputs before they are read
        self._params_changed = True
        self._ft_inputs: set[int] | None = None
        self._real_getters: dict[tuple[int, ...], Any] = {}
        self._real_setters: dict[tuple[int, ...], Any] = {}
        self._last_get: tuple[list[int] | None, Any] = (None, None)
        self._last_set: tuple[list[int] | None, Any] = (None, None)
        self._mode = "instantiated"  # -> "initialization" -> "step"
        self.time = 0.0

    # ----------------------------------------------------------------------------------- declaring
    def _declare(
        self,
        var: Any,
        start: Any,
        kind: type,
        depends_on: tuple[str, ...] | None = None,
        unit: str | None = None,
        bounds: tuple[Any, Any] = (None, None),
    ) -> int:
        vr = len(self.values)
        self._attributes[vr] = _type_attributes(var.name, kind, start, unit, bounds)
        self.values.append(start)
        self._types.append(kind)
        self._names[var.name] = vr
        {float: self._real_vrs, int: self._int_vrs, bool: self._bool_vrs, str: self._str_vrs}[kind].add(vr)
        values = self.values
        var.getter = lambda: values[vr]
        if var.causality != Fmi2Causality.output:
            var.setter = lambda value: self._set(vr, value)
        self.register_variable(var, nested=False)
        assert var.value_reference == vr
        if depends_on is not None:
            self._dependencies[vr] = tuple(self._names[n] for n in depends_on)
        return vr

    def parameter(
        self,
        name: str,
        start: Any,
        description: str = "",
        tunable: bool = False,
        unit: str | None = None,
        bounds: tuple[Any, Any] = (None, None),
    ) -> int:
        """Declare a parameter (fixed, or tunable during stepping) with start value ``start``.

        A Real needs its ``unit`` (``names.NO_SINGLE_UNIT`` if it has none); ``bounds`` = (min, max) is the
        closed range every value the model accepts lies in (None: unbounded).
        """
        kind = type(start)
        cls = {float: Real, int: Integer, bool: Boolean, str: String}[kind]
        var = cls(
            name,
            causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
            description=_described(name, description, kind, unit),
        )
        vr = self._declare(var, start, kind, unit=unit, bounds=bounds)
        self._starts[vr] = start
        self._param_vrs.append(vr)
        if not tunable:
            self._fixed_vrs.add(vr)
        return vr

    def input(self, name: str, start: Any = 0.0, description: str = "", unit: str | None = None) -> int:
        """Declare an input, Real (continuous) or, for an int/bool start, Integer/Boolean (discrete)."""
        kind = type(start)
        cls = {float: Real, int: Integer, bool: Boolean}[kind]
        variability = None if kind is float else Fmi2Variability.discrete
        var = cls(
            name,
            causality=Fmi2Causality.input,
            variability=variability,
            description=_described(name, description, kind, unit),
        )
        vr = self._declare(var, start, kind, unit=unit)
        self._starts[vr] = start
        self._input_vrs.add(vr)
        return vr

    def output(
        self,
        name: str,
        description: str = "",
        depends_on: tuple[str, ...] = (),
        discrete: bool = False,
        start: Any = 0.0,
        unit: str | None = None,
    ) -> int:
        """Declare an output (Real unless ``start`` is an int/bool); ``depends_on`` names the inputs it
        feeds through at the same instant."""
        kind = type(start)
        cls = {float: Real, int: Integer, bool: Boolean}[kind]
        var = cls(
            name,
            causality=Fmi2Causality.output,
            variability=Fmi2Variability.discrete if discrete or kind is not float else Fmi2Variability.continuous,
            initial=Fmi2Initial.calculated,
            description=_described(name, description, kind, unit),
        )
        if depends_on:
            self._feedthrough = True
        return self._declare(var, start, kind, depends_on=tuple(depends_on), unit=unit)

    def vr(self, name: str) -> int:
        return self._names[name]

    def value(self, name: str) -> Any:
        return self.values[self._names[name]]

    @staticmethod
    def group(vrs) -> Group:
        """Variables read or written together (e.g. the inputs of one vector), as :meth:`read` and
        :meth:`write` take them: a consecutive group is one slice of the value table."""
        return Group(vrs)

    def read(self, vrs: list[int]) -> list[Any]:
        """The values of ``vrs`` (a :meth:`group`, or any list of value references) as a new list."""
        if vrs.__class__ is Group and vrs.block is not None:
            return self.values[vrs.block]
        v = self.values
        return [v[vr] for vr in vrs]

    def write(self, vrs: list[int], values: Any) -> None:
        """Write output values (a sequence matching ``vrs``, a :meth:`group` or any list)."""
        if vrs.__class__ is Group and vrs.block is not None and len(values) == vrs.n:
            self.values[vrs.block] = values
            return
        table = self.values
        for vr, value in zip(vrs, values, strict=True):
            table[vr] = value

    # --------------------------------------------------------------------------- subclass hooks
    def initialize_model(self) -> None:
        """Build the model from parameter values; raise auv_core.params.ParameterError on bad ones."""

    def advance(self, time: float, step: float) -> None:
        """Advance the model from ``time`` by ``step`` and write the outputs at ``time + step``."""
        raise NotImplementedError

    def update_feedthrough(self) -> None:
        """Recompute direct-feedthrough outputs from the current inputs (only if any are declared)."""

    def tunables_changed(self) -> None:
        """Apply tunable parameters changed during stepping; raise on bad values.

        The default rebuilds the model from the parameters and puts the dynamic state back.
        """
        state = copy.deepcopy(self.hidden_state())
        self.initialize_model()
        self.restore_hidden_state(state)

    def hidden_state(self) -> dict[str, Any]:
        """Model state that is not a declared variable, JSON-serialisable (floats, lists, dicts), built
        afresh on each call (it is stored as it is: no reference into the live model may be kept)."""
        return {}

    def restore_hidden_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`hidden_state`."""

    # ---------------------------------------------------------------------------- FMI callbacks
    def _set(self, vr: int, value: Any) -> None:
        if self._mode == "step" and vr in self._fixed_vrs:
            name = self.vars[vr].name
            raise FmuError(self.where(self.time), f"parameter {name} is fixed and cannot change after initialization")
        kind = self._types[vr]
        if kind is float:
            value = float(value)
        elif kind is int:
            value = int(value)
        elif kind is bool:
            value = bool(value)
        else:
            value = str(value)
        self.values[vr] = value
        if vr in self._input_vrs:
            if vr in self._feedthrough_inputs():
                self._stale = True
        else:
            self._params_changed = True

    def _check(self, vrs: list[int], allowed: set[int], kind: str) -> None:
        if not allowed.issuperset(vrs):
            bad = [vr for vr in vrs if vr not in allowed]
            raise FmuError(self.where(self.time), f"value reference(s) {bad} are not {kind} variables")

    def _refresh(self) -> None:
        """Bring the model and the outputs up to date with the parameters and inputs set so far."""
        if self._mode == "instantiated":
            return
        try:
            if self._params_changed:
                if self._mode == "step":
                    self.tunables_changed()
                else:
                    self.initialize_model()
                self._params_changed = False
            if self._feedthrough:
                self.update_feedthrough()
        except Exception as exc:
            raise self._failure(self.time, exc) from exc
        self._stale = False

    def _read(self, vrs: list[int], allowed: set[int], kind: str) -> list[Any]:
        self._check(vrs, allowed, kind)
        if self._stale or self._params_changed:
            self._refresh()
        v = self.values
        return [v[vr] for vr in vrs]

    # The two calls a master makes every step: validated once per list of value references, then an
    # itemgetter (get) or a plain store (set), with no per-variable Python work beyond that; errors are
    # reported as _reported does, inline (no wrapper frame per call).
    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            last_vrs, reader = self._last_get
            if vrs != last_vrs:  # a master asks for the same list every step: then one list comparison
                key = tuple(vrs)
                reader = self._real_getters.get(key)
                if reader is None:
                    self._check(vrs, self._real_vrs, "Real")
                    block = _block(key)
                    if block is not None:

                        def reader(values, block=block):  # consecutive references: one slice, already a list
                            return values[block]
                    elif len(key) > 1:

                        def reader(values, getter=itemgetter(*key)):
                            return list(getter(values))
                    else:

                        def reader(values, key=key):
                            return [values[i] for i in key]

                    self._real_getters[key] = reader
                self._last_get = (list(vrs), reader)
            if self._stale or self._params_changed:
                self._refresh()
            return reader(self.values)
        except BaseException as exc:
            self._report("fmi2GetReal", exc)
            raise

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            if vrs == self._last_set[0]:
                plan = self._last_set[1]
            else:
                plan = self._setter_plan(vrs)
                self._last_set = (list(vrs), plan)
            if plan:
                stale, block = plan
                if block is not None and len(values) == block.stop - block.start:
                    self.values[block] = values
                else:
                    v = self.values
                    for vr, value in zip(vrs, values, strict=True):
                        v[vr] = value
                if stale:
                    self._stale = True
            else:
                for vr, value in zip(vrs, values, strict=True):
                    self._set(vr, value)
        except BaseException as exc:
            self._report("fmi2SetReal", exc)
            raise

    def _setter_plan(self, vrs: list[int]) -> Any:
        """(marks outputs stale, slice or None) for a list of inputs; False if it holds anything else."""
        key = tuple(vrs)
        plan = self._real_setters.get(key)
        if plan is None:
            self._check(vrs, self._real_vrs, "Real")
            if self._input_vrs.issuperset(key):
                plan = (bool(self._feedthrough_inputs().intersection(key)), _block(key))
            else:
                plan = False  # parameters among them: the checked path
            self._real_setters[key] = plan
        return plan

    def _feedthrough_inputs(self) -> set[int]:
        if self._ft_inputs is None:
            self._ft_inputs = set().union(*self._dependencies.values()) if self._dependencies else set()
        return self._ft_inputs

    @_reported("fmi2GetInteger")
    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._read(vrs, self._int_vrs, "Integer")

    @_reported("fmi2SetInteger")
    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._check(vrs, self._int_vrs, "Integer")
        for vr, value in zip(vrs, values, strict=True):
            self._set(vr, value)

    @_reported("fmi2GetBoolean")
    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._read(vrs, self._bool_vrs, "Boolean")

    @_reported("fmi2SetBoolean")
    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._check(vrs, self._bool_vrs, "Boolean")
        for vr, value in zip(vrs, values, strict=True):
            self._set(vr, value)

    @_reported("fmi2GetString")
    def get_string(self, vrs: list[int]) -> list[str]:
        return self._read(vrs, self._str_vrs, "String")

    @_reported("fmi2SetString")
    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._check(vrs, self._str_vrs, "String")
        for vr, value in zip(vrs, values, strict=True):
            self._set(vr, value)

    def where(self, time: float | None = None) -> str:
        when = f" at t = {time:.9g} s" if time is not None else ""
        return f"{self.modelName} instance {self.instance_name!r}{when}"

    def _failure(self, time: float, exc: Exception) -> FmuError:
        """An exception of the model as an FmuError naming this instance and ``time``."""
        return exc if isinstance(exc, FmuError) else FmuError(self.where(time), exc)

    def _report(self, function: str, exc: BaseException) -> None:
        """Log an exception that leaves an FMI callback as one line (:data:`ERROR_FORMAT`), once; a bug (an
        exception that is not an FmuError) with its traceback as an OK message of category logAll."""
        if getattr(exc, "_auvfmu_reported", False):
            return
        exc._auvfmu_reported = True
        if isinstance(exc, FmuError):
            where, detail = exc.where, exc.detail
        else:
            where, detail = self.where(self.time), " ".join(f"{type(exc).__name__}: {exc}".split()).rstrip(":")
        self.log(f"{where}: {function}: {detail}", Fmi2Status.error, ERROR_CATEGORY)
        if isinstance(exc, Exception) and not isinstance(exc, FmuError):
            self.log("".join(traceback.format_exception(exc)), Fmi2Status.ok, "logAll")

    @_reported("fmi2SetupExperiment")
    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.time = float(start_time)

    @_reported("fmi2EnterInitializationMode")
    def enter_initialization_mode(self) -> None:
        self._mode = "initialization"
        self._params_changed = True

    @_reported("fmi2ExitInitializationMode")
    def exit_initialization_mode(self) -> None:
        # Built afresh here whatever happened in initialization mode, so a bad parameter fails this call.
        self._params_changed = True
        self._refresh()
        self._mode = "step"
        self._stale = self._feedthrough

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            now = self.time
            if (
                self._mode != "step"
                or abs(current_time - now) > 1e-12 * (abs(now) if abs(now) > 1.0 else 1.0)
                or not 0.0 < step_size < math.inf
            ):
                self._refuse_step(current_time, step_size)
            if self._stale or self._params_changed:
                self._refresh()
            try:
                self.advance(current_time, step_size)
            except Exception as exc:
                raise self._failure(current_time, exc) from exc
            self.time = current_time + step_size
            if self._feedthrough:
                self._stale = True  # the state moved on: outputs follow at the next read
            return True
        except BaseException as exc:
            self._report("fmi2DoStep", exc)
            raise

    def _refuse_step(self, current_time: float, step_size: float) -> None:
        if self._mode != "step":
            raise FmuError(self.where(current_time), "doStep called before initialization ended")
        if not 0.0 < step_size < math.inf:
            raise FmuError(self.where(current_time), f"communication step {step_size!r} must be > 0")
        raise FmuError(
            self.where(current_time),
            f"communication point {current_time!r} does not match this FMU's time {self.time!r} "
            "(a step was skipped or repeated; compute t = n*h)",
        )

    # --------------------------------------------------------------------------------- FMU state
    @_reported("fmi2GetFMUstate")
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "values": list(self.values),
            "time": self.time,
            "mode": self._mode,
            "stale": self._stale,
            "params_changed": self._params_changed,
            "hidden": self.hidden_state(),  # fresh lists by contract: no copy needed on the frequent save
        }

    @_reported("fmi2SetFMUstate")
    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        values = state["values"]
        if len(values) != len(self.values):
            raise FmuError(self.where(self.time), f"FMU state has {len(values)} variables, expected {len(self.values)}")
        self.values[:] = values
        self.time = state["time"]
        self._mode = state["mode"]
        if self._mode != "instantiated":
            # Rebuild from the restored parameter values (tunables may have changed since the state was
            # saved), then put the hidden state back on top.
            self.initialize_model()
        self.restore_hidden_state(copy.deepcopy(state["hidden"]))
        self.values[:] = values  # last: building the model may have written outputs of the initial state
        self._stale = state["stale"]
        self._params_changed = state["params_changed"]

    # ------------------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        root = super().to_xml(model_options or {})
        for sv in root.iter("ScalarVariable"):
            vr = int(sv.get("valueReference"))
            element = sv[0]  # Real, Integer, Boolean or String
            for key, value in self._attributes[vr].items():
                element.set(key, value)
            # Full-precision start values: repr() of a float round-trips, pythonfmu's 16 digits do not.
            if element.tag == "Real" and vr in self._starts:
                element.set("start", _xml_double(float(self._starts[vr])))
        units = sorted({a["unit"] for a in self._attributes.values() if "unit" in a})
        if units:
            definitions = Element("UnitDefinitions")
            for unit in units:
                node = SubElement(definitions, "Unit", name=unit)
                SubElement(node, "BaseUnit", {base: str(e) for base, e in sorted(base_units(unit).items())})
                if unit in DISPLAY_UNITS:
                    name, factor = DISPLAY_UNITS[unit]
                    SubElement(node, "DisplayUnit", name=name, factor=_xml_double(factor))
            # The schema's order: ModelExchange?, CoSimulation?, UnitDefinitions?, TypeDefinitions?, ...
            interfaces = [i for i, child in enumerate(root) if child.tag in ("ModelExchange", "CoSimulation")]
            root.insert(interfaces[-1] + 1 if interfaces else 0, definitions)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        index = {vr: vr + 1 for vr in range(len(self.values))}  # ModelVariables are listed in vr order
        outputs = sorted(self._dependencies)
        if outputs:
            node = SubElement(structure, "Outputs")
            for vr in outputs:
                deps = self._dependencies[vr]
                SubElement(node, "Unknown", index=str(index[vr]), dependencies=" ".join(str(index[d]) for d in deps))
            init = SubElement(structure, "InitialUnknowns")
            params = [index[p] for p in self._param_vrs]
            for vr in outputs:
                # During initialization an output may also depend on any parameter (e.g. x on x0).
                deps = sorted(set(params) | {index[d] for d in self._dependencies[vr]})
                SubElement(init, "Unknown", index=str(index[vr]), dependencies=" ".join(map(str, deps)))
        return root


class ControllerSlave(AuvSlave):
    """Base of the controller FMUs: a sampled-data controller core of ``auv_core.control`` as a slave.

    A subclass sets ``kind`` (``"dlismc"``, ``"pid"``, ``"dlpid"``). The controller samples at the
    communication points: its outputs at t_n follow from the inputs set at t_n and the state committed by
    the previous doStep (direct feedthrough, declared per output in ModelStructure from the core's
    ``OUTPUT_DEPENDENCIES``), and are held over [t_n, t_n + h); doStep commits the core's state from the
    sample at t_n. Parameters are the core's ``PARAMETERS`` (tunable as they declare), with the ``paper``
    preset of ``controllers.toml`` as start values. A controller with a position loop also outputs its
    virtual velocities ``u_d ... r_d``.
    """

    kind = ""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        from auv_core.control.common import MEASURED, REFERENCE
        from auv_core.control.presets import CLASSES, CONTROLLERS, controller_preset
        from auv_core.names import AXES, FORCE_UNITS, UNITS, controller_units, derivative_unit

        core = CONTROLLERS[self.kind]
        self._core_class = CLASSES[self.kind]
        self._specs = core.PARAMETERS
        dependencies = core.OUTPUT_DEPENDENCIES
        used = set().union(*dependencies.values())
        start = controller_preset(self.kind, "paper")
        units = controller_units(self.kind)
        for spec in self._specs:
            unit = units[spec.name] if spec.kind is float else None
            self.parameter(spec.name, start[spec.name], spec.description, spec.tunable, unit, spec.bounds)

        def doc(name: str) -> str:
            unused = "" if name in used else " (not used by this controller)"
            if name in MEASURED:
                return f"measured {name}{unused}"
            base = name.split("_d")[0]
            order = 2 if name.endswith("_ddot") else 1 if name.endswith("_dot") else 0
            what = ("", ", first derivative", ", second derivative")[order]
            return f"reference {base}{what}{unused}"

        def unit(name: str) -> str:
            base = name.split("_d")[0]
            return derivative_unit(UNITS[base], 2 if name.endswith("_ddot") else 1 if name.endswith("_dot") else 0)

        self._in_measured = self.group(self.input(n, 0.0, doc(n), unit(n)) for n in MEASURED)
        self._in_reference = self.group(self.input(n, 0.0, doc(n), unit(n)) for n in REFERENCE)
        self._out_tau = self.group(
            self.output(f"tau_{a}", f"commanded generalised force, {a} axis, clipped to +-tau_max",
                        depends_on=dependencies[f"tau_{a}"], discrete=True, unit=FORCE_UNITS[a])
            for a in AXES
        )  # fmt: skip
        self._out_nud = self.group(
            self.output(f"{a}_d", f"virtual velocity {a}_d of the position loop, clipped",
                        depends_on=dependencies[f"{a}_d"], discrete=True, unit=UNITS[a])
            for a in AXES
            if f"{a}_d" in dependencies
        )  # fmt: skip
        self.controller = None

    def initialize_model(self) -> None:
        self.controller = self._core_class({spec.name: self.value(spec.name) for spec in self._specs})

    def update_feedthrough(self) -> None:
        controller = self.controller
        self.write(
            self._out_tau, controller.output(self.time, self.read(self._in_measured), self.read(self._in_reference))
        )
        if self._out_nud:
            self.write(self._out_nud, controller.virtual_velocity)

    def advance(self, time: float, step: float) -> None:
        if not self.controller.pending:  # e.g. right after an FMU state was restored
            self.update_feedthrough()
        self.controller.commit(step)

    def hidden_state(self) -> dict[str, Any]:
        return self.controller.get_state() if self.controller is not None else {}

    def restore_hidden_state(self, state: dict[str, Any]) -> None:
        if state and self.controller is not None:
            self.controller.set_state(state)
