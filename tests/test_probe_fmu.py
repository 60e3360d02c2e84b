"""The probe FMU (tests/probe.py, tests/test_fmus/probe.c) does what its header says, proved through fmpy's
FMU2Slave and simulate_fmu directly (not through our master, which the probe exists to test)."""

from __future__ import annotations

from ctypes import byref

import fmpy
import pytest
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
    fmi2True,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu
from probe import build_probe_fmu

# Measured on the Modelica Association's Reference FMU Stair (built from github:modelica/Reference-FMUs with
# cmake -DFMI_VERSION=2), FMI 2.0 co-simulation through fmpy 0.3: its counter reaches 10 at t = 9 s and the
# doStep that gets there returns fmi2Discard with fmi2Terminated true and fmi2LastSuccessfulTime 9.0. The
# discarded step starts at these points for these step sizes:
STAIR_STOP = 9.0
STAIR_DISCARDED_STEP = {0.2: 8.8, 0.5: 8.5, 0.7: 8.4, 2.0: 8.0}
# and fmpy.simulate_fmu with its defaults (DefaultExperiment 0..10 s, 0.2 s) ends at t = 9.0 with 46 rows.
STAIR_SIMULATE_ROWS = 46


def _route(env, name, status, category, message) -> None:
    if env in Probe.instances:
        Probe.instances[env].messages.append((status, message.decode()))
    else:  # an FMU of fmpy's default callbacks while the proxy points here
        printLogMessage(env, name, status, category, message)


_ROUTE = fmi2CallbackLoggerTYPE(_route)
_FMPY_DEFAULT = fmi2CallbackLoggerTYPE(printLogMessage)  # the proxy keeps a bare pointer: keep these alive


class Probe:
    """One instance of a probe FMU through FMU2Slave, its variables by name, its log messages kept.

    fmpy's logger proxy formats messages for one process-wide logger (the last one registered), so every
    instance gets the same logger and its own componentEnvironment, by which the logger routes messages."""

    instances: dict[int, Probe] = {}

    def __init__(self, fmu, tmp_path, *, logging_on: bool = False, format_messages: bool = True):
        self.md = fmpy.read_model_description(fmu)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []  # (status, message)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _ROUTE
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks.componentEnvironment = id(self)
        Probe.instances[id(self)] = self
        if format_messages:
            addLoggerProxy(byref(self._callbacks))
        unzipped = fmpy.extract(fmu, unzipdir=tmp_path / f"unzipped_{id(self)}")
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="probe")  # fmt: skip
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def free(self) -> None:
        self.slave.freeInstance()
        del Probe.instances[id(self)]

    def _typed(self, name: str, action: str):
        v = self.vars[name]
        kind = {"Enumeration": "Integer"}.get(v.type, v.type)
        return getattr(self.slave, f"{action}{kind}"), v.valueReference

    def get(self, name: str):
        function, vr = self._typed(name, "get")
        value = function([vr])[0]
        return value.decode() if isinstance(value, bytes) else value

    def set(self, name: str, value) -> None:
        function, vr = self._typed(name, "set")
        function([vr], [value])

    def initialize(self, start_time: float = 0.0, **parameters) -> None:
        self.slave.setupExperiment(startTime=start_time)
        for name, value in parameters.items():
            self.set(name, value)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def fails(self, call, *args) -> str:
        """The message logged by a call that must fail with fmi2Error."""
        before = len(self.messages)
        with pytest.raises(FMICallException) as caught:
            call(*args)
        assert caught.value.status == fmi2Error
        return " ".join(message for _, message in self.messages[before:])


@pytest.fixture
def probe(tmp_path):
    """Factory of probe instances, freed at the end of the test; restores fmpy's default logger."""
    made = []

    def make(fmu, **options) -> Probe:
        made.append(Probe(fmu, tmp_path, **options))
        return made[-1]

    yield make
    for p in made:
        p.free()
    restore = fmi2CallbackFunctions()
    restore.logger = _FMPY_DEFAULT
    addLoggerProxy(byref(restore))


VARIANTS = {
    "default": {},
    "extras": {"n_extra": 3},
    "resets": {"resets_parameters_in_setup": True},
    "ignores_p": {"ignores_set_of_p": True},
    "no_state": {"can_get_set_state": False},
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_is_valid_against_fmpys_schema_and_checks(tmp_path, variant):
    fmu = build_probe_fmu(tmp_path, "Probe_" + variant, **VARIANTS[variant])
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(fmu, validate=True)
    assert md.coSimulation.modelIdentifier == "Probe_" + variant
    assert md.coSimulation.canGetAndSetFMUstate == VARIANTS[variant].get("can_get_set_state", True)
    assert len(md.modelVariables) == 26 + 2 * VARIANTS[variant].get("n_extra", 0)


def test_model_structure_declares_exactly_the_feedthrough(probe_fmu):
    md = fmpy.read_model_description(probe_fmu)
    outputs = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert {name: deps for name, deps in outputs.items() if deps} == {
        "r_out": ["r_in"], "i_out": ["i_in"], "b_out": ["b_in"], "s_out": ["s_in"]}  # fmt: skip
    initial = {u.variable.name: [d.name for d in u.dependencies] for u in md.initialUnknowns}
    assert set(initial) == set(outputs)
    assert initial["p_out"] == ["p"] and initial["mode_out"] == ["mode"] and initial["count"] == []
    mode = next(v for v in md.modelVariables if v.name == "mode")
    assert [(item.name, item.value) for item in mode.declaredType.items] == [
        ("Option 1", "1"), ("Option 2", "2"), ("Option 3", "3")]  # fmt: skip


def test_start_values_and_parameters_set_after_setup_are_held(probe, probe_fmu):
    p = probe(probe_fmu)
    p.initialize()
    held = {name: p.get(name) for name in ("r_param_out", "i_param_out", "b_param_out", "s_param_out", "p_out",
                                          "mode_out", "terminate_at", "bad_status")}  # fmt: skip
    assert held == {"r_param_out": 1.5, "i_param_out": 7, "b_param_out": 1, "s_param_out": "hello", "p_out": 1.0,
                    "mode_out": 1, "terminate_at": float("inf"), "bad_status": 0}  # fmt: skip
    q = probe(probe_fmu)
    q.initialize(r_start=-2.25, i_start=-9, b_start=False, s_start="set after setup", p=4.0, mode=3)
    assert [q.get(name) for name in ("r_start", "i_start", "b_start", "s_start", "p", "mode")] == [
        -2.25, -9, 0, "set after setup", 4.0, 3]  # fmt: skip
    assert [q.get(name) for name in ("r_param_out", "i_param_out", "b_param_out", "s_param_out", "p_out",
                                     "mode_out")] == [-2.25, -9, 0, "set after setup", 4.0, 3]  # fmt: skip


def test_inputs_reach_their_outputs_without_a_step(probe, probe_fmu):
    p = probe(probe_fmu)
    p.initialize()
    for name, value in (("r_in", 2.5), ("i_in", -3), ("b_in", True), ("s_in", "through")):
        p.set(name, value)
        assert p.get(name.replace("_in", "_out")) == value
    assert p.get("count") == 0


def test_step_outputs_count_steps_from_the_start_time(probe, probe_fmu):
    p = probe(probe_fmu)
    p.initialize(start_time=1.0)
    assert (p.get("time_out"), p.get("count"), p.get("flag"), p.get("label")) == (1.0, 0, 0, "step 0")
    h = 0.25
    for n in range(3):
        p.slave.doStep(1.0 + n * h, h)
    assert (p.get("time_out"), p.get("count"), p.get("flag"), p.get("label")) == (1.75, 3, 1, "step 3")
    p.slave.doStep(1.75, h)
    assert (p.get("count"), p.get("flag"), p.get("label")) == (4, 0, "step 4")
    assert not p.slave.getBooleanStatus(fmi2Terminated)


@pytest.mark.parametrize("h", sorted(STAIR_DISCARDED_STEP))
def test_asks_to_stop_like_stair(probe, probe_fmu, h):
    p = probe(probe_fmu)
    p.initialize(terminate_at=STAIR_STOP)
    n = 0
    while True:
        try:
            p.slave.doStep(n * h, h)
        except FMICallException as stop:
            assert stop.status == fmi2Discard
            break
        n += 1
        assert n < 100, "the probe never asked to stop"
    assert n * h == pytest.approx(STAIR_DISCARDED_STEP[h])
    assert p.slave.getBooleanStatus(fmi2Terminated)
    assert p.slave.getRealStatus(fmi2LastSuccessfulTime) == STAIR_STOP
    assert (p.get("time_out"), p.get("count")) == (STAIR_STOP, n + 1)  # the outputs at the last successful time
    assert "asks to stop at t = 9" in p.messages[-1][1] and p.messages[-1][0] == fmi2Discard
    assert "fmi2DoStep is not allowed" in p.fails(p.slave.doStep, n * h, h)
    p.slave.terminate()


def test_simulate_fmu_stops_where_it_stops_on_stair(probe_fmu):
    stopped = fmpy.simulate_fmu(probe_fmu, start_values={"terminate_at": STAIR_STOP}, output=["count", "time_out"])
    assert len(stopped) == STAIR_SIMULATE_ROWS
    assert (stopped["time"][-1], stopped["time_out"][-1], stopped["count"][-1]) == (STAIR_STOP, STAIR_STOP, 45)
    whole = fmpy.simulate_fmu(probe_fmu, output=["count"])
    assert (whole["time"][-1], whole["count"][-1]) == (10.0, 50)


def test_fmu_state_is_a_deep_copy_including_strings_and_the_stop(probe, probe_fmu):
    p = probe(probe_fmu)
    p.initialize(terminate_at=1.0)
    h = 0.25
    p.set("s_in", "before")
    p.slave.doStep(0.0, h)
    p.slave.doStep(h, h)
    saved = p.slave.getFMUstate()
    p.set("s_in", "after")
    p.set("i_in", 5)
    p.slave.doStep(2 * h, h)
    with pytest.raises(FMICallException):
        p.slave.doStep(3 * h, h)  # reaches terminate_at
    assert p.slave.getBooleanStatus(fmi2Terminated)
    p.slave.setFMUstate(saved)
    assert [p.get(n) for n in ("s_in", "s_out", "label", "count", "i_out", "time_out")] == [
        "before", "before", "step 2", 2, 0, 0.5]  # fmt: skip
    assert not p.slave.getBooleanStatus(fmi2Terminated)
    p.slave.doStep(2 * h, h)  # the restored state steps again
    assert p.get("label") == "step 3"
    p.slave.freeFMUstate(saved)
    p.slave.setFMUstate(again := p.slave.getFMUstate())
    p.slave.freeFMUstate(again)
    assert p.get("s_out") == "before"


def test_a_build_without_state_refuses_get_fmu_state(probe, tmp_path):
    p = probe(build_probe_fmu(tmp_path, can_get_set_state=False))
    p.initialize()
    assert 'canGetAndSetFMUstate="false"' in p.fails(p.slave.getFMUstate)


def test_resets_parameters_in_setup_loses_values_set_before_it(probe, tmp_path):
    resets = build_probe_fmu(tmp_path, "Resets", resets_parameters_in_setup=True)
    before, after = probe(resets), probe(resets)
    for p in (before, after):
        p.set("p", 3.0)
        p.set("s_start", "set before setup")
    before.initialize()
    assert (before.get("p_out"), before.get("s_param_out")) == (1.0, "hello")
    after.initialize(p=3.0, s_start="set after setup")
    assert (after.get("p_out"), after.get("s_param_out")) == (3.0, "set after setup")
    ordinary = probe(build_probe_fmu(tmp_path, "Ordinary"))
    ordinary.set("p", 3.0)
    ordinary.initialize()
    assert ordinary.get("p_out") == 3.0


def test_ignores_set_of_p_accepts_and_drops_it(probe, tmp_path):
    p = probe(build_probe_fmu(tmp_path, ignores_set_of_p=True))
    p.initialize(p=3.0, r_start=2.0)
    assert (p.get("p"), p.get("p_out"), p.get("r_param_out")) == (1.0, 1.0, 2.0)
    assert p.messages == []


@pytest.mark.parametrize("bad_status", [-1, 7])
def test_bad_status_is_returned_raw_from_a_computed_step(probe, probe_fmu, bad_status):
    p = probe(probe_fmu)
    p.initialize(bad_status=bad_status)
    try:  # fmpy raises on a status above Warning only: 7 raises, -1 comes back
        status = p.slave.fmi2DoStep(p.slave.component, 0.0, 0.5, fmi2True)
    except FMICallException as raised:
        status = raised.status
    assert status == bad_status
    assert (p.get("count"), p.get("time_out")) == (1, 0.5)
    assert f"returns the status {bad_status} at t = 0.5" in p.messages[-1][1]


def test_mode_takes_the_items_of_its_enumeration(probe, probe_fmu):
    p = probe(probe_fmu)
    p.initialize(mode=2)
    assert p.get("mode_out") == 2
    q = probe(probe_fmu)
    assert "mode = 4 is not an item of Mode (1, 2, 3) (t = 0)" in q.fails(q.set, "mode", 4)


def test_calls_in_the_wrong_state_fail_with_a_message(probe, probe_fmu):
    p = probe(probe_fmu)
    assert 'fmi2GetReal is not allowed in state "instantiated"' in p.fails(p.get, "r_out")
    assert 'fmi2DoStep is not allowed in state "instantiated"' in p.fails(p.slave.doStep, 0.0, 0.1)
    p.initialize(start_time=2.0)
    assert "fmi2SetupExperiment is not allowed" in p.fails(p.slave.setupExperiment, None, 0.0)
    assert "is fixed, it cannot be set after initialization (t = 2)" in p.fails(p.set, "p", 2.0)
    assert "is an output, it cannot be set" in p.fails(p.set, "count", 3)
    assert "communication point 1.5 is not the FMU's time 2" in p.fails(p.slave.doStep, 1.5, 0.1)
    assert "step size 0 at t = 2 is not positive" in p.fails(p.slave.doStep, 2.0, 0.0)
    assert "no Real variable with value reference 99" in p.fails(p.slave.getReal, [99])
    p.slave.doStep(2.0, 0.1)  # still usable after those refusals
    assert p.get("count") == 1


def test_log_messages_carry_printf_arguments(probe, probe_fmu):
    formatted = probe(probe_fmu, logging_on=True)
    assert formatted.messages == [(0, "instantiated probe (26 variables)")]
    raw = probe(probe_fmu, logging_on=True, format_messages=False)
    assert raw.messages == [(0, "instantiated %s (%d variables)")]
    assert raw.fails(raw.set, "mode", 5) == "fmi2SetInteger: mode = %d is not an item of Mode (1, 2, 3) (t = %g)"
    silent = probe(probe_fmu)
    assert silent.messages == []  # without loggingOn: errors and warnings only


def test_a_build_with_100000_variables_loads_and_steps(probe, tmp_path):
    n = 50_000  # extra parameters and as many extra outputs: 100,026 variables
    fmu = build_probe_fmu(tmp_path, "Probe100k", n_extra=n)
    p = probe(fmu)
    p.initialize(**{f"extra[{n}]": -1.0})
    p.slave.doStep(0.0, 0.1)
    assert len(p.md.modelVariables) == 26 + 2 * n
    assert (p.get("extra_out[1]"), p.get(f"extra_out[{n - 1}]"), p.get(f"extra_out[{n}]")) == (0.5, (n - 1) / 2, -1.0)
