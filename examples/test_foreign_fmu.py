"""Unit tests of an FMU you received, with orchestrator.testing (docs/TESTING_FMUS.md): copy this file
beside your FMU and change what it checks.

The "received" FMU here is DisturbanceC.fmu, the ocean disturbance hand-written in C (docs/C_FMU.md), as if a
supplier had sent it with a data sheet saying: no inputs; outputs tau_d_u ... tau_d_r; each
tau_d_j(t) = bias_j + amplitude_j sin(omega_j t + phase_j) plus optional band-limited noise; state
save/restore supported; non-physical parameters refused. Our own Python Disturbance.fmu plays the
supplier's reference implementation, whose results reach us as a CSV file written by fmpy.

Run it with ``pytest examples/test_foreign_fmu.py`` after ``auv-cosim build``, or on another FMU with
``RECEIVED_FMU=path/to/Other.fmu`` (then change the checks to its data sheet).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from orchestrator import CosimError, FmuUnderTest, assert_matches_reference

BUILD = Path(__file__).resolve().parent.parent / "build" / "fmus"
RECEIVED = Path(os.environ.get("RECEIVED_FMU", BUILD / "DisturbanceC.fmu"))
REFERENCE_IMPLEMENTATION = BUILD / "Disturbance.fmu"
AXES = ("u", "v", "w", "p", "q", "r")
NOISE = {"noise_rms_u": 1.5, "noise_rms_r": 0.5, "noise_components": 24, "seed": 3}


@pytest.fixture(scope="module")
def received() -> Path:
    if not RECEIVED.is_file():
        pytest.skip(f"{RECEIVED} is missing: run `auv-cosim build` first")
    return RECEIVED


def test_the_interface_is_the_data_sheets(received):
    with FmuUnderTest(received) as fmu:
        assert fmu.inputs == []
        assert fmu.outputs == [f"tau_d_{a}" for a in AXES]


def test_without_noise_each_output_is_its_sinusoid(received):
    phases = {f"phase_{a}": 0.1 * k for k, a in enumerate(AXES)}
    with FmuUnderTest(received, parameters={**phases, "bias_w": 0.5}) as fmu:
        result = fmu.simulate(stop_time=20.0, step_size=0.1)
        coefficients = {a: fmu.get(f"bias_{a}", f"amplitude_{a}", f"omega_{a}", f"phase_{a}") for a in AXES}
    t = result["time"]
    assert len(t) == 201 and t[-1] == 20.0
    for a, (bias, amplitude, omega, phase) in coefficients.items():
        expected = bias + amplitude * np.sin(omega * t + phase)
        np.testing.assert_allclose(result[f"tau_d_{a}"], expected, rtol=0, atol=1e-12)


def test_it_matches_the_suppliers_reference_results(received, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.util import write_csv

    if not REFERENCE_IMPLEMENTATION.is_file():
        pytest.skip(f"{REFERENCE_IMPLEMENTATION} is missing: run `auv-cosim build` first")
    # The supplier's reference CSV (here made on the spot by fmpy from the reference implementation).
    reference_csv = tmp_path / "Disturbance_reference.csv"
    reference = simulate_fmu(str(REFERENCE_IMPLEMENTATION), stop_time=10.0, step_size=0.05, output_interval=0.05,
                             start_values=NOISE)  # fmt: skip
    write_csv(str(reference_csv), reference)

    with FmuUnderTest(received, parameters=NOISE) as fmu:
        result = fmu.simulate(stop_time=10.0, step_size=0.05)
    assert_matches_reference(result, reference_csv, rtol=1e-9, atol=1e-9)
    assert np.ptp(result["tau_d_u"] - 10.0 * np.sin(0.6 * result["time"])) > 0.5  # the noise is in there


def test_a_saved_state_replays_the_same_outputs(received):
    with FmuUnderTest(received, parameters=NOISE) as fmu:
        fmu.simulate(stop_time=5.0, step_size=0.1)
        halfway = fmu.get_state()
        first = fmu.simulate(stop_time=10.0, step_size=0.1)
        fmu.set_state(halfway)
        assert fmu.time == 5.0
        again = fmu.simulate(stop_time=10.0, step_size=0.1)
    for name in first.dtype.names:
        np.testing.assert_array_equal(first[name], again[name])


@pytest.mark.parametrize("parameter,value", [("noise_components", 0), ("omega_q", math.nan), ("noise_rms_v", -1.0)])
def test_a_non_physical_parameter_is_refused_with_its_name(received, parameter, value):
    with FmuUnderTest(received, parameters={parameter: value}) as fmu, pytest.raises(CosimError) as info:
        fmu.initialize()
    assert f"parameter {parameter} = " in str(info.value)
