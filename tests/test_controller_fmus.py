"""The three controller FMUs as FMI 2.0 components: validation, declared and actual feedthrough, start values,
FMU state, tunable and fixed parameters, and errors that name the culprit."""

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from auv_core.control import controller_preset
from auv_core.control.presets import parameter_specs

KINDS = {"DlismcController": "dlismc", "PidController": "pid", "DlpidController": "dlpid"}
COORDS = ["x", "y", "z", "phi", "theta", "psi"]
AXES = ["u", "v", "w", "p", "q", "r"]
MEASURED = COORDS + AXES
REFERENCE = [f"{c}_d" for c in COORDS] + [f"{c}_d_dot" for c in COORDS] + [f"{c}_d_ddot" for c in COORDS]
INPUTS = MEASURED + REFERENCE
TAU = [f"tau_{a}" for a in AXES]
NUD = [f"{a}_d" for a in AXES]
H = 0.01


def outputs_of(name):
    return TAU + (NUD if name != "PidController" else [])


def pid_gains(names, kp, ki, kd):
    out = {}
    for n in names:
        out |= {f"Kp_{n}": kp, f"Ki_{n}": ki, f"Kd_{n}": kd}
    return out


# Generic, unsaturated operating conditions with every coupling present (Ixx, Iyy, Izz all different,
# every gain non-zero, compensation on), so that each true dependency shows in the outputs.
GENERIC = {
    "DlismcController": {**controller_preset("dlismc", "tuned"), "Izz": 90.0, "Ixx": 45.0},
    "PidController": {**pid_gains(COORDS, 40.0, 5.0, 3.0), "compensate_reaction_torque": True},
    "DlpidController": {
        **pid_gains(COORDS, 1.0, 0.2, 0.1),
        **pid_gains(AXES, 60.0, 5.0, 2.0),
        "compensate_reaction_torque": True,
    },
}


def generic_inputs(t):
    """Smooth, small, all non-zero inputs at time t."""
    values = {}
    for k, name in enumerate(INPUTS):
        scale = 0.3 if name in COORDS[3:] or name.startswith(("phi", "theta", "psi")) else 1.0
        values[name] = scale * (0.2 + 0.1 * math.sin(1.3 * t + 0.7 * k) + 0.05 * k / len(INPUTS))
    # References close to the measurement keep every loop in its linear region.
    for c in COORDS:
        values[f"{c}_d"] = values[c] + 0.03 * math.cos(0.9 * t + len(c))
    return values


def start(name, p):
    s = controller_preset(KINDS[name], "paper")
    return {k: v for k, v in p.items() if k in s and v != s[k]}


def driven(fmu, name, steps=10, instance="c"):
    c = fmu(name, instance)
    c.initialize(start(name, GENERIC[name]))
    for n in range(steps):
        c.set(generic_inputs(n * H))
        c.step(H)
    c.set(generic_inputs(steps * H))
    return c


# --------------------------------------------------------------------------------------- structure
@pytest.mark.parametrize("name", sorted(KINDS))
def test_controller_fmu_validates_and_declares_its_interface(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []
    md = read_model_description(str(fmu_paths[name]))
    assert md.coSimulation.modelIdentifier == name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert inputs == INPUTS  # docs/INTERFACES.md: measured x ... r, reference x_d ..., *_d_dot, *_d_ddot
    assert outputs == outputs_of(name)
    assert all(v.variability == "discrete" for v in md.modelVariables if v.causality == "output")


@pytest.mark.parametrize("name", sorted(KINDS))
def test_model_structure_lists_real_dependencies_only(fmu_paths, name):
    md = read_model_description(str(fmu_paths[name]))
    assert {u.variable.name for u in md.outputs} == set(outputs_of(name))
    for unknown in md.outputs:
        deps = [d.name for d in unknown.dependencies]
        assert deps, unknown.variable.name  # direct feedthrough
        assert all(d.causality == "input" for d in unknown.dependencies)
        assert not any(d.endswith("_ddot") for d in deps)  # no controller uses eta_d_ddot
        if name == "PidController":
            assert not set(deps) & set(AXES + [f"{c}_d_dot" for c in COORDS])  # the PID uses eta and eta_d only
    for unknown in md.initialUnknowns:
        declared = {d.name for u in md.outputs if u.variable.name == unknown.variable.name for d in u.dependencies}
        assert {d.name for d in unknown.dependencies if d.causality == "input"} == declared


@pytest.mark.parametrize("name", sorted(KINDS))
def test_outputs_feed_through_exactly_the_declared_inputs(fmu, fmu_paths, name):
    # Empirically: an undeclared input leaves the output bit for bit; a declared one moves it.
    md = read_model_description(str(fmu_paths[name]))
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    c = driven(fmu, name)
    names = outputs_of(name)
    base = c.get(names)
    limit = GENERIC[name].get("tau_max", 200.0)
    assert all(abs(t) < limit for t in base[:6]), base  # an unsaturated operating point
    if name != "PidController":
        assert all(abs(v) < 1.0 for v in base[6:]), base  # nu_d not clipped
    point = generic_inputs(10 * H)
    for inp in INPUTS:
        c.set({inp: point[inp] + 1e-4})
        moved = c.get(names)
        c.set({inp: point[inp]})
        for out, before, after in zip(names, base, moved, strict=True):
            if inp in declared[out]:
                assert after != before, f"{out} is declared to depend on {inp} but did not move"
            else:
                assert after == before, f"{out} moved with {inp}, which it does not declare"
    assert c.get(names) == base
    c.step(H)  # and the FMU carries on normally
    assert not c.fatal


@pytest.mark.parametrize("name", sorted(KINDS))
def test_start_values_are_the_paper_preset(fmu_paths, name):
    md = read_model_description(str(fmu_paths[name]))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    preset = controller_preset(KINDS[name], "paper")
    assert set(params) == set(preset)
    for key, value in preset.items():
        v = params[key]
        if isinstance(value, bool):
            assert v.type == "Boolean" and v.start == ("true" if value else "false"), key
        elif isinstance(value, int):
            assert v.type == "Integer" and int(v.start) == value, key
        elif isinstance(value, str):
            assert v.type == "String" and v.start == value, key
        else:
            assert v.type == "Real" and float(v.start) == value, key
    tunable = {s.name for s in parameter_specs(KINDS[name]) if s.tunable}
    assert {k for k, v in params.items() if v.variability == "tunable"} == tunable
    assert all(k.startswith(("alpha", "eps", "Kp", "Ki", "Kd")) or "filter" in k or "max" in k for k in tunable)


# ------------------------------------------------------------------------------------------ state
@pytest.mark.parametrize("name", sorted(KINDS))
def test_get_and_set_fmu_state_restores_a_run_bit_for_bit(fmu, name):
    c = fmu(name, "c")
    c.initialize(start(name, GENERIC[name]))
    names = outputs_of(name)

    def drive(k0, k1, skip_first_set=False):
        out = []
        for k in range(k0, k1):
            if not (skip_first_set and k == k0):
                c.set(generic_inputs(k * H) | {"x_d": 0.5 * math.sin(0.05 * k)})
            out.append(c.get(names))
            c.slave.doStep(k * H, H)
        return out

    drive(0, 100)
    c.set(generic_inputs(100 * H) | {"x_d": 0.5 * math.sin(0.05 * 100)})
    c.get(names)
    state = c.slave.getFMUstate()  # saved with inputs set and outputs computed, before doStep
    first = drive(100, 250, skip_first_set=True)
    c.slave.setFMUstate(state)
    assert drive(100, 250, skip_first_set=True) == first
    blob = c.slave.serializeFMUstate(state)
    c.slave.freeFMUstate(state)
    restored = c.slave.deSerializeFMUstate(blob)
    c.slave.setFMUstate(restored)
    assert drive(100, 250, skip_first_set=True) == first
    c.slave.freeFMUstate(restored)


def test_changing_a_tunable_gain_keeps_the_integrators(fmu):
    # DLISMC, constant x error e at eta = 0: h_x integrates alpha2 e; after alpha2_x changes at step n,
    # u_d = -(alpha2' e + eps sat(alpha1 e + h_n)) / alpha1 with h_n from the old gain, and h goes on
    # integrating with the new one.
    p = controller_preset("dlismc", "tuned") | {"nu_d_max_linear": 50.0}
    a1, a2, eps, a2_new, e = p["alpha1_x"], p["alpha2_x"], p["eps_x"], 0.9, 0.8
    c = fmu("DlismcController", "c")
    c.initialize(start("DlismcController", p))
    c.set({"x": e})
    c.step(H, 200)
    c.set({"alpha2_x": a2_new})
    h_n = -a1 * e + 200 * H * a2 * e
    assert c.get1("u_d") == pytest.approx(-(a2_new * e + eps * max(-1, min(1, a1 * e + h_n))) / a1, rel=1e-12)
    c.step(H, 100)
    h_n += 100 * H * a2_new * e
    assert c.get1("u_d") == pytest.approx(-(a2_new * e + eps * max(-1, min(1, a1 * e + h_n))) / a1, rel=1e-12)


def test_pid_gain_change_is_bumpless(fmu):
    # The integral term itself is the state (Ki applied when integrating): changing Ki leaves the output.
    c = fmu("PidController", "c")
    c.initialize({"Ki_z": 4.0})
    c.set({"z_d": 0.05})
    c.step(H, 100)
    before = c.get1("tau_w")
    c.set({"Ki_z": 40.0})
    assert c.get1("tau_w") == before
    c.step(H)
    assert c.get1("tau_w") == pytest.approx(before + H * 40.0 * 0.05, rel=1e-12)


@pytest.mark.parametrize(
    "name,parameter,value",
    [("DlismcController", "m0", 300.0), ("DlismcController", "anti_windup", True), ("PidController", "tau_max", 10.0)],
)
def test_fixed_parameters_cannot_change_after_initialization(fmu, name, parameter, value):
    c = fmu(name, "c")
    c.initialize()
    c.step(H, 2)
    with pytest.raises(FMICallException):
        c.set({parameter: value})
    assert f"parameter {parameter} is fixed" in c.log_text


# ------------------------------------------------------------------------------------------ errors
BAD = [
    ("DlismcController", {"alpha1_x": 0.0}, "alpha1_x"),
    ("DlismcController", {"alpha1_r": 0.0}, "alpha1_r"),
    ("DlismcController", {"eps_u": -0.1}, "eps_u"),
    ("DlismcController", {"alpha2_psi": float("nan")}, "alpha2_psi"),
    ("DlismcController", {"nu_dot_filter_time": -0.01}, "nu_dot_filter_time"),
    ("DlismcController", {"nu_d_dot_filter_time": float("inf")}, "nu_d_dot_filter_time"),
    ("DlismcController", {"nu_d_max_linear": 0.0}, "nu_d_max_linear"),
    ("DlismcController", {"m0": 0.0}, "m0"),
    ("DlismcController", {"Ixx": 0.5}, "Ixx"),  # M not positive definite
    ("DlismcController", {"reaction_torque_mode": "propellor"}, "reaction_torque_mode"),
    ("PidController", {"Kp_x": float("inf")}, "Kp_x"),
    ("PidController", {"derivative_filter_time": -1.0}, "derivative_filter_time"),
    ("PidController", {"tau_max": 0.0}, "tau_max"),
    ("PidController", {"sigma": 0.0}, "sigma"),
    ("DlpidController", {"Ki_r": float("nan")}, "Ki_r"),
    ("DlpidController", {"nu_d_max_angular": -1.0}, "nu_d_max_angular"),
    ("DlpidController", {"K_T": 0.0}, "K_T"),
]


@pytest.mark.parametrize("name,parameters,culprit", BAD, ids=[f"{b[0]}-{b[2]}" for b in BAD])
def test_bad_controller_parameter_fails_initialization_with_its_name(fmu, name, parameters, culprit):
    bad = fmu(name, "bad")
    bad.set(parameters)
    bad.slave.setupExperiment(startTime=0.0)
    bad.slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        bad.slave.exitInitializationMode()
    assert [e.split(": fmi2ExitInitializationMode: ")[1].split(" = ")[0] for e in bad.errors()] == [
        f"parameter {culprit}"
    ], bad.log_text


def test_a_bad_tunable_value_during_the_run_is_an_error_naming_it(fmu):
    c = fmu("DlismcController", "c")
    c.initialize()
    c.step(H, 3)
    c.set({"alpha1_psi": 0.0})
    with pytest.raises(FMICallException):
        c.get(["tau_r"])
    assert "parameter alpha1_psi = 0.0 must be non-zero" in c.log_text


@pytest.mark.parametrize(
    "name,variable", [("DlismcController", "q"), ("PidController", "z_d"), ("DlpidController", "psi_d_dot")]
)
def test_a_non_finite_input_is_an_error_naming_it_and_the_time(fmu, name, variable):
    c = fmu(name, "c")
    c.initialize()
    c.step(H, 5)
    c.set({variable: float("nan")})
    with pytest.raises(FMICallException):
        c.get(["tau_u"])
    assert f"input {variable} = nan at t = 0.05 s is not a finite number" in c.log_text


def test_inputs_a_controller_does_not_use_may_be_anything(fmu):
    # The PID uses eta and eta_d only; eta_d_ddot is unused by every controller.
    c = fmu("PidController", "c")
    c.initialize()
    c.set({"u": float("nan"), "x_d_dot": float("inf"), "psi_d_ddot": float("nan"), "x_d": 0.1})
    assert np.all(np.isfinite(c.get(TAU)))
    c.step(H)
    assert not c.fatal
