"""What other tools read from our FMUs' modelDescription.xml: units with SI base units, deg display units,
parameter bounds that agree with the core's rules, and a clean bill from fmpy and fmutool."""

from __future__ import annotations

import math
import re

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_checkers import assert_fmutool_clean, fmutool_check

from auv_core.control.common import MEASURED, REFERENCE
from auv_core.names import (
    AXES,
    COORDINATES,
    FORCE_UNITS,
    NO_SINGLE_UNIT,
    UNITS,
    VEHICLE_UNITS,
    controller_units,
    derivative_unit,
    disturbance_units,
    reference_units,
)
from auv_core.params import STATE_NAMES
from fmus.packaging import rewrite_entry

PYTHON_FMUS = ("AuvPlant", "Disturbance", "Reference", "DlismcController", "PidController", "DlpidController")
KIND = {"DlismcController": "dlismc", "PidController": "pid", "DlpidController": "dlpid"}


def reference_input_unit(name: str) -> str:
    base = name.split("_d")[0]
    return derivative_unit(UNITS[base], 2 if name.endswith("_ddot") else 1 if name.endswith("_dot") else 0)


def table_units(model: str) -> dict[str, str]:
    """The unit of every Real variable of ``model``, from auv_core.names (NO_SINGLE_UNIT: none)."""
    if model == "AuvPlant":
        return {
            **VEHICLE_UNITS,
            **{f"{n}0": UNITS[n] for n in STATE_NAMES},
            **{f"tau_{a}": FORCE_UNITS[a] for a in AXES},
            **{f"tau_d_{a}": FORCE_UNITS[a] for a in AXES},
            **{n: UNITS[n] for n in STATE_NAMES},
            **{f"tau_applied_{a}": FORCE_UNITS[a] for a in AXES},
            "reaction_torque": "N.m",
        }
    if model == "Disturbance":
        coefficients = {f"{k}_{a}": u for a in AXES for k, u in disturbance_units(a).items()}
        return {**coefficients, "noise_bandwidth": "rad/s", **{f"tau_d_{a}": FORCE_UNITS[a] for a in AXES}}
    if model == "Reference":
        coefficients = {f"{c}_d_{k}": u for c in COORDINATES for k, u in reference_units(c).items()}
        return {**coefficients, **{n: reference_input_unit(n) for n in REFERENCE}}
    return {
        **controller_units(KIND[model]),
        **{n: UNITS[n] for n in MEASURED},
        **{n: reference_input_unit(n) for n in REFERENCE},
        **{f"tau_{a}": FORCE_UNITS[a] for a in AXES},
        **{f"{a}_d": UNITS[a] for a in AXES},
    }


def model_descriptions(fmu_paths):
    return {name: read_model_description(str(fmu_paths[name])) for name in PYTHON_FMUS}


def exponents(md, unit: str) -> dict[str, int]:
    base = next(u for u in md.unitDefinitions if u.name == unit).baseUnit
    return {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(base, k)}


def test_every_variable_has_the_unit_of_the_table(fmu_paths):
    for model, md in model_descriptions(fmu_paths).items():
        table = table_units(model)
        for v in md.modelVariables:
            if v.type == "Real":
                expected = table[v.name]
                assert (v.unit or NO_SINGLE_UNIT) == expected, (model, v.name, v.unit, expected)
            else:
                assert v.unit is None, (model, v.name)  # FMI 2.0 gives units to Reals only
        # The only Reals without a unit are the ones the table says have none (the shared thrust limit).
        bare = {v.name for v in md.modelVariables if v.type == "Real" and not v.unit}
        assert bare <= {"tau_max"}, (model, bare)


# SI base units written out by hand, independently of auv_core.names' unit algebra.
BASE = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m": {"kg": 1, "m": -1},
    "kg/s": {"kg": 1, "s": -1},
    "kg/m3": {"kg": 1, "m": -3},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
    "1/s": {"s": -1},
    "1/m": {"m": -1},
    "1/(m.s)": {"m": -1, "s": -1},
    "s/rad": {"s": 1, "rad": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/(rad.s)": {"kg": 1, "m": 2, "s": -3, "rad": -1},
}


def test_unit_definitions_state_si_base_units_of_every_unit_used(fmu_paths):
    seen = set()
    for model, md in model_descriptions(fmu_paths).items():
        defined = {u.name for u in md.unitDefinitions}
        used = {v.unit for v in md.modelVariables if v.unit}
        assert used == defined, (model, used ^ defined)  # every unit used is defined, nothing else
        for unit in defined & set(BASE):
            assert exponents(md, unit) == BASE[unit], (model, unit)
            seen.add(unit)
    assert len(seen) >= 20  # most of the hand-written table was checked


def test_angles_and_angular_rates_display_in_degrees(fmu_paths):
    for model, md in model_descriptions(fmu_paths).items():
        for unit in md.unitDefinitions:
            if unit.name in ("rad", "rad/s", "rad/s2"):
                (display,) = unit.displayUnits
                assert display.name == unit.name.replace("rad", "deg")
                assert display.factor * math.pi == pytest.approx(180.0, rel=1e-15) and display.offset == 0.0
        for v in md.modelVariables:
            if v.unit in ("rad", "rad/s", "rad/s2"):
                assert v.displayUnit == v.unit.replace("rad", "deg"), (model, v.name)


def test_every_fmu_has_angles_with_a_deg_display_unit(fmu_paths):
    for model, md in model_descriptions(fmu_paths).items():
        assert any(v.displayUnit == "deg" for v in md.modelVariables), model


def test_bracketed_units_in_descriptions_agree_with_the_declared_unit(fmu_paths):
    for model, md in model_descriptions(fmu_paths).items():
        for v in md.modelVariables:
            written = re.search(r"\[([^\]]*)\]$", v.description or "")
            if v.type == "Real" and v.unit:
                assert written is not None, (model, v.name, v.description)
                assert written.group(1) == ("-" if v.unit == "1" else v.unit), (model, v.name, v.description)
            elif written is not None:
                assert written.group(1) == "-", (model, v.name, v.description)  # a count


def dims(md, *names_or_units: str) -> dict[str, int]:
    """Base-unit exponents of a product of variables (by name) and units (in BASE)."""
    units = {v.name: v.unit for v in md.modelVariables}
    total: dict[str, int] = {}
    for item in names_or_units:
        factor = exponents(md, units[item]) if item in units else BASE[item]
        for k, e in factor.items():
            total[k] = total.get(k, 0) + e
    return {k: e for k, e in total.items() if e}


def test_declared_units_make_the_model_equations_dimensionally_consistent(fmu_paths):
    mds = model_descriptions(fmu_paths)
    plant = mds["AuvPlant"]
    for a in AXES:  # damping (dt1 |u| + dt2) u and (d1 |p| + d2) p, paper Eq. 10
        quadratic, linear = ("dt1", "dt2") if a in "uvw" else ("d1", "d2")
        assert dims(plant, quadratic, a, a) == dims(plant, linear, a) == dims(plant, f"tau_{a}")
    assert dims(plant, "m0", "m/s2") == dims(plant, "tau_u")
    assert dims(plant, "K_Q", "D_p", "tau_u") == dims(plant, "reaction_torque") == dims(plant, "tau_p")
    dist, ref = mds["Disturbance"], mds["Reference"]
    for a in AXES:
        assert dims(dist, f"omega_{a}", "s") == dims(dist, f"phase_{a}") == BASE["rad"]
        assert dims(dist, f"amplitude_{a}") == dims(dist, f"tau_d_{a}") == dims(plant, f"tau_d_{a}")
    for c in COORDINATES:
        assert dims(ref, f"{c}_d_rate", "s") == dims(ref, f"{c}_d") == dims(ref, f"{c}_d_dot", "s")
        assert dims(ref, f"{c}_d_omega", "s") == BASE["rad"]
    smc, pid, dlpid = mds["DlismcController"], mds["PidController"], mds["DlpidController"]
    for c, a in zip(COORDINATES, AXES, strict=True):
        # DLISMC: S = alpha1 e + h, h_dot = alpha2 e, S_dot = -eps sat(S): S is a pure number.
        for error in (c, a):
            assert dims(smc, f"alpha1_{error}", error) == {}
            assert dims(smc, f"alpha2_{error}", error, "s") == {}
            assert dims(smc, f"eps_{error}", "s") == {}
        # PID: tau = Kp e + Ki int(e) - Kd d(eta)/dt; DLPID outer gives a rate, inner a force.
        for md, error, out, rate in ((pid, c, f"tau_{a}", f"{c}_d_dot"), (dlpid, a, f"tau_{a}", None)):
            assert dims(md, f"Kp_{error}", error) == dims(md, out)
            assert dims(md, f"Ki_{error}", error, "s") == dims(md, out)
            assert dims(md, f"Kd_{error}", rate or error, *([] if rate else ["1/s"])) == dims(md, out)
        assert dims(dlpid, f"Kp_{c}", c) == dims(dlpid, f"Ki_{c}", c, "s") == dims(dlpid, f"{c}_d_dot")
        assert dims(dlpid, f"Kd_{c}") == {}
        assert dims(smc, f"{a}_d") == dims(smc, a)


# ------------------------------------------------------------------------------------------ bounds
def bounded_parameters(md):
    return [v for v in md.modelVariables if v.causality == "parameter" and (v.min is not None or v.max is not None)]


def outside(v, which: str):
    bound = float(v.min if which == "min" else v.max)
    if v.type == "Integer":
        return int(bound) - 1 if which == "min" else int(bound) + 1
    return math.nextafter(bound, -math.inf if which == "min" else math.inf)


def test_physical_parameters_declare_bounds_that_contain_their_start(fmu_paths):
    mds = model_descriptions(fmu_paths)
    plant = {v.name: v for v in mds["AuvPlant"].modelVariables}
    for name in ("m0", "Ixx", "Iyy", "Izz", "rho", "g", "D_p", "K_T", "dt1", "d2", "tau_max"):
        assert float(plant[name].min) == 0.0 and plant[name].max is None, name
    assert (plant["sigma"].min, plant["sigma"].max) == ("-1.0", "1.0")
    assert (plant["c_cor"].min, plant["c_cor"].max, plant["substeps"].min) == ("1", "2", "1")
    pid = {v.name: v for v in mds["PidController"].modelVariables}
    assert pid["Kp_x"].min is None  # the core accepts any finite PID gain, negative ones included
    assert float(pid["derivative_filter_time"].min) == 0.0
    smc = {v.name: v for v in mds["DlismcController"].modelVariables}
    assert float(smc["eps_u"].min) == 0.0 and smc["alpha1_x"].min is None  # alpha1 must only be non-zero
    for md in mds.values():
        for v in bounded_parameters(md):
            start = float(v.start)
            assert v.min is None or float(v.min) <= start, (md.modelName, v.name)
            assert v.max is None or start <= float(v.max), (md.modelName, v.name)


def test_a_value_just_outside_a_declared_bound_is_refused_by_the_fmu(fmu, fmu_paths):
    # min/max may be looser than the core (m0 = 0 is inside min = 0 and refused) but never stricter: what
    # the core accepts, a tool must not warn about. So every value outside the bounds fails, naming itself.
    checked = 0
    for model, md in model_descriptions(fmu_paths).items():
        for v in bounded_parameters(md):
            for which in ("min", "max"):
                if getattr(v, which) is None:
                    continue
                value = outside(v, which)
                instance = fmu(model, "bounds")
                instance.set({v.name: value})
                with pytest.raises(FMICallException):
                    instance.initialize()
                errors = instance.errors()
                assert errors and f"parameter {v.name} = " in errors[0], (model, v.name, value, instance.log_text)
                instance.free()
                checked += 1
    assert checked >= 60


# --------------------------------------------------------------------------------- other checkers
def test_every_fmu_is_clean_for_fmpy_and_fmutool(fmu_paths):
    for name in PYTHON_FMUS:
        path = fmu_paths[name]
        assert validate_fmu(str(path)) == [], name
        assert_fmutool_clean(path)


def test_fmutool_check_finds_a_misplaced_unit_definitions_element(fmu_paths, tmp_path):
    # The negative control: the check above can fail. UnitDefinitions after LogCategories breaks the schema.
    def misplace(xml: bytes) -> bytes:
        text = xml.decode()
        units = re.search(r"  <UnitDefinitions>.*?</UnitDefinitions>\n", text, re.S).group(0)
        return text.replace(units, "").replace("  <ModelVariables>", units + "  <ModelVariables>").encode()

    broken = rewrite_entry(fmu_paths["Reference"], tmp_path / "Broken.fmu", "modelDescription.xml", misplace)
    proc = fmutool_check(broken)
    assert proc.returncode != 0 and "UnitDefinitions" in proc.stdout + proc.stderr
    assert validate_fmu(str(broken)) != []
