"""orchestrator.testing, the public helper for users' own FMU unit tests, on the probe FMU (a C FMU whose
every output is known: r_out = r_in, i_out = i_in, ..., count = doSteps done, time_out = its time)."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.errors import CosimError
from orchestrator.testing import (
    FmuUnderTest,
    assert_matches_reference,
    compare_with_reference,
    read_csv,
    write_csv,
)


def test_inputs_are_interpolated_or_held_and_reach_feedthrough_outputs_at_the_same_point(probe_fmu):
    inputs = {
        "r_in": ([0.0, 1.0], [0.0, 10.0]),  # a ramp: linear between samples
        "i_in": ([0.0, 0.25, 0.5], [1, 2, 3]),  # held from each sample on
        "b_in": lambda t: t >= 0.3,
        "s_in": "constant",
    }
    with FmuUnderTest(probe_fmu, parameters={"p": 2.5, "mode": "Option 2"}) as fmu:
        result = fmu.simulate(1.0, 0.1, inputs=inputs)
        assert fmu.time == pytest.approx(1.0)
    t = np.array([0.1 * n for n in range(11)])
    assert list(result["time"]) == list(t)  # t_n = t0 + n h, not a running sum
    np.testing.assert_array_equal(result["r_out"], np.interp(t, [0, 1], [0, 10]))
    assert list(result["i_out"]) == [1, 1, 1, 2, 2, 3, 3, 3, 3, 3, 3]
    assert list(result["b_out"]) == [bool(x >= 0.3) for x in t] and set(result["s_out"]) == {"constant"}
    assert list(result["count"]) == list(range(11))
    np.testing.assert_allclose(result["time_out"], t, rtol=1e-15)  # the probe's own clock is t + h
    assert set(result["p_out"]) == {2.5} and set(result["mode_out"]) == {2}


def test_an_input_array_in_fmpys_shape_and_a_choice_of_outputs(probe_fmu):
    signal = np.array([(0.0, 1.0), (0.5, 2.0)], dtype=[("time", float), ("r_in", float)])
    with FmuUnderTest(probe_fmu) as fmu:
        result = fmu.simulate(0.5, 0.25, inputs=signal, outputs=["r_out"])
    assert result.dtype.names == ("time", "r_out") and list(result["r_out"]) == [1.0, 1.5, 2.0]


def test_a_saved_state_restores_the_fmu_and_the_clock(probe_fmu):
    with FmuUnderTest(probe_fmu) as fmu:
        fmu.simulate(0.5, 0.1)
        snapshot = fmu.get_state()
        first = fmu.simulate(1.0, 0.1, inputs={"r_in": lambda t: t * t})
        fmu.set_state(snapshot)
        assert fmu.time == pytest.approx(0.5) and fmu["count"] == 5
        again = fmu.simulate(1.0, 0.1, inputs={"r_in": lambda t: t * t})
    for name in first.dtype.names:
        np.testing.assert_array_equal(first[name], again[name])


def test_step_by_step_and_a_request_to_stop(probe_fmu):
    with FmuUnderTest(probe_fmu, parameters={"terminate_at": 0.25}) as fmu:
        assert fmu.step(0.1) and fmu.step(0.1)
        assert not fmu.step(0.1)  # discarded: the FMU asks to end at 0.25
        assert fmu.terminated and fmu.get("count", "time_out") == (3, 0.25)
        assert "asks to stop" in fmu.log_text


def test_unknown_names_are_errors_with_a_suggestion(probe_fmu):
    with pytest.raises(CosimError, match=r"no variable 'r_inn' \(did you mean 'r_in'"):
        FmuUnderTest(probe_fmu, parameters={"r_inn": 1.0})
    with FmuUnderTest(probe_fmu) as fmu, pytest.raises(CosimError, match="did you mean 'r_out'"):
        fmu.simulate(0.1, 0.1, outputs=["r_ot"])


def test_a_reference_from_another_importer_matches_and_a_changed_one_is_reported(probe_fmu, tmp_path):
    from fmpy import simulate_fmu

    # The reference is fmpy's own simulation of the same FMU: an importer independent of ours.
    signal = np.array([(0.0, 0.0), (1.0, 3.0)], dtype=[("time", float), ("r_in", float)])
    reference = simulate_fmu(str(probe_fmu), stop_time=1.0, step_size=0.05, output_interval=0.05, input=signal,
                             output=["r_out", "time_out", "count"])  # fmt: skip
    path = tmp_path / "reference.csv"
    write_csv(reference, path)
    assert read_csv(path).dtype.names == ("time", "r_out", "time_out", "count")
    with FmuUnderTest(probe_fmu) as fmu:
        ours = fmu.simulate(1.0, 0.05, inputs=signal)
    assert_matches_reference(ours, path, rtol=0, atol=1e-12, columns=["time_out", "count"])
    # fmpy samples a feedthrough output after the step, before it sets the next input: its r_out at t_n+1
    # is ours at t_n (we set the inputs of t_n, then read: y(t_n) = u(t_n)). The documented difference.
    np.testing.assert_allclose(reference["r_out"][1:], ours["r_out"][:-1], rtol=1e-14)
    # A coarser reference grid is compared at its own points (ours interpolated there).
    assert compare_with_reference(ours, reference[::4], rtol=0, atol=1e-12, columns=["time_out"]) == []
    changed = read_csv(write_csv(ours, tmp_path / "ours.csv"))
    assert compare_with_reference(ours, changed, rtol=0, atol=0) == []  # written and read back bit for bit
    changed["r_out"][7] += 1e-3
    with pytest.raises(AssertionError) as info:
        assert_matches_reference(ours, changed, rtol=1e-6, atol=1e-6, columns=["r_out", "count"])
    text = str(info.value)
    assert "r_out: 1 of 21 points outside the tolerance; worst at t = 0.35 s" in text and "count" not in text
    assert compare_with_reference(ours, changed, atol={"r_out": 2e-3}) == []  # a tolerance per column


def test_a_reference_beyond_the_result_or_naming_an_absent_column_is_an_error(probe_fmu, tmp_path):
    with FmuUnderTest(probe_fmu) as fmu:
        ours = fmu.simulate(0.5, 0.1, outputs=["r_out"])
    longer = np.array([(0.0, 0.0), (1.0, 0.0)], dtype=[("time", float), ("r_out", float)])
    with pytest.raises(CosimError, match="beyond the result"):
        compare_with_reference(ours, longer)
    other = np.array([(0.0, 0.0)], dtype=[("time", float), ("r_ou", float)])
    with pytest.raises(CosimError, match="no column 'r_ou' \\(did you mean 'r_out'"):
        compare_with_reference(ours, other)


def test_an_fmi3_fmu_is_driven_like_an_fmi2_one(tmp_path):
    from fmi3_block import build_fmi3_block

    # Fmi3Block: x' = u integrated as x += h u from x0, y = k x, i_out = i_in + 1 (feedthrough)
    with FmuUnderTest(build_fmi3_block(tmp_path), parameters={"x0": 1.0, "k": 2.0}) as fmu:
        result = fmu.simulate(0.5, 0.1, inputs={"u": 3.0, "i_in": ([0.0, 0.25], [4, 7])}, outputs=["x", "y", "i_out"])
        saved = fmu.get_state()
        assert fmu.step(0.1) and fmu["x"] != result["x"][-1]
        fmu.set_state(saved)
        assert fmu["x"] == result["x"][-1] and fmu.time == pytest.approx(0.5)
    x = [1.0]
    for _ in range(5):
        x.append(x[-1] + 0.1 * 3.0)
    assert list(result["x"]) == x and list(result["y"]) == [2.0 * v for v in x]
    assert list(result["i_out"]) == [5, 5, 5, 8, 8, 8]


@pytest.mark.parametrize("series, message", [
    (([0.0, 1.0], [1.0]), "as many values as times"),
    (([], []), "at least one"),
    (([0.0, 1.0, 0.5], [1.0, 2.0, 3.0]), "non-decreasing times"),
])  # fmt: skip
def test_an_input_series_of_unequal_lengths_or_decreasing_times_is_refused(probe_fmu, series, message):
    with FmuUnderTest(probe_fmu) as fmu, pytest.raises(ValueError, match=message):
        fmu.simulate(1.0, 0.1, inputs={"r_in": series})


def test_an_fmi3_fmus_own_error_is_given_without_the_function_name_it_leads_with(tmp_path):
    from fmi3_block import build_fmi3_block

    from orchestrator.errors import FmuCallError

    # Fmi3Block logs "fmi3SetFloat64: not settable" when an output is set; the error names the function already
    with FmuUnderTest(build_fmi3_block(tmp_path)) as fmu, pytest.raises(FmuCallError) as info:
        fmu.set(x=2.0)
    assert info.value.message == "not settable" and info.value.function == "fmi3SetFloat64"
