"""Non-physical or unknown parameters fail at initialization, naming the parameter; nothing is left half-done."""

import pytest
from fmpy.fmi1 import FMICallException

from fmus.auvfmu import ERROR_FORMAT

NAN = float("nan")
CASES = [
    ("AuvPlant", {"m0": 0.0}, "m0"),
    ("AuvPlant", {"m0": -215.0}, "m0"),
    ("AuvPlant", {"Ixx": 0.5}, "Ixx"),  # below m0 zG^2 = 0.5375: M not positive definite
    ("AuvPlant", {"zG": 2.0}, "Ixx"),  # m0 zG^2 = 860 > Ixx: M not positive definite
    ("AuvPlant", {"reaction_torque_mode": "propellor"}, "reaction_torque_mode"),
    ("AuvPlant", {"dt2": NAN}, "dt2"),
    ("AuvPlant", {"x0": NAN}, "x0"),
    ("AuvPlant", {"theta0": 1.5703}, "theta0"),
    ("AuvPlant", {"c_cor": 3}, "c_cor"),
    ("AuvPlant", {"substeps": 0}, "substeps"),
    ("AuvPlant", {"sigma": 0.0}, "sigma"),
    ("Disturbance", {"omega_q": NAN}, "omega_q"),
    ("Disturbance", {"noise_rms_v": -1.0}, "noise_rms_v"),
    ("Disturbance", {"noise_components": 0}, "noise_components"),
    ("Reference", {"scene": 7}, "scene"),
    ("Reference", {"scene": 0, "psi_d_omega": NAN}, "psi_d_omega"),
]


@pytest.mark.parametrize("name,parameters,culprit", CASES, ids=[f"{c[0]}-{c[2]}" for c in CASES])
def test_bad_parameter_fails_initialization_with_its_name(fmu, name, parameters, culprit):
    bad = fmu(name, "bad")
    bad.set(parameters)
    bad.slave.setupExperiment(startTime=0.0)
    bad.slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        bad.slave.exitInitializationMode()
    # One clean line: what the master shows as "<file> (component 'bad'): <detail>".
    errors = bad.errors()
    assert len(errors) == 1, bad.log_text
    line = ERROR_FORMAT.match(errors[0])
    assert line is not None, errors[0]
    assert (line["model"], line["instance"], line["time"]) == (name, "bad", "0")
    assert line["function"] == "fmi2ExitInitializationMode"
    assert line["detail"].startswith(f"parameter {culprit} = "), errors[0]
    # A new instance of the same FMU in the same process is unaffected: no half-initialised state leaks.
    good = fmu(name, "good")
    good.initialize()
    good.step(0.01, 5)
    assert not good.fatal


def test_fixed_parameters_cannot_change_after_initialization(fmu):
    plant = fmu("AuvPlant", "plant")
    plant.initialize()
    plant.step(0.01, 2)
    with pytest.raises(FMICallException):
        plant.set({"m0": 300.0})
    assert "parameter m0 is fixed" in plant.log_text


def test_a_skipped_communication_point_is_refused(fmu):
    plant = fmu("AuvPlant", "plant")
    plant.initialize()
    plant.slave.doStep(0.0, 0.01)
    with pytest.raises(FMICallException):
        plant.slave.doStep(0.03, 0.01)
    assert "communication point 0.03 does not match this FMU's time 0.01" in plant.log_text
