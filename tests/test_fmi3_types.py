"""Every FMI 3.0 type across connections, arrays, a structural parameter, and the connection rules of the type
registry (orchestrator/types.py): widening exact, narrowing refused unless asked and then checked, never
wrapped or rounded. On Fmi3Types.fmu, a C FMU the suite builds (tests/test_fmus/fmi3_types.c)."""

from __future__ import annotations

import numpy as np
import pytest
from fmi3_types import TYPES, build_fmi3_types

from orchestrator import types
from orchestrator.errors import CosimError, ParameterError, SystemFileError
from orchestrator.execution import simulate
from orchestrator.results import read_results
from orchestrator.ssp import write_ssd

VALUES_A = {"Float32": 0.1, "Float64": 0.1, "Int8": -100, "UInt8": 200, "Int16": -30000, "UInt16": 60000,
            "Int32": -2_000_000_000, "UInt32": 4_000_000_000, "Int64": -9_000_000_000_000_000_000,
            "UInt64": 18_000_000_000_000_000_000, "Boolean": True, "String": "héllo", "Binary": "c0ffee"}  # fmt: skip
VALUES_B = {"Float32": -2.5, "Float64": 1e300, "Int8": 7, "UInt8": 0, "Int16": 12, "UInt16": 1, "Int32": 5,
            "UInt32": 3, "Int64": 2**40, "UInt64": 2**63, "Boolean": False, "String": "b",
            "Binary": "00ff"}  # fmt: skip
AS_HELD = {"Float32": float(np.float32(0.1)), "Binary": "c0ffee"}  # what the FMU holds and results record


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_fmi3_types(tmp_path_factory.mktemp("fmi3types"))


def system(path, fmu, links, parameters=None, narrowing=(), algorithm=None, stop=0.3):
    write_ssd(path, "types", {"a": str(fmu), "b": str(fmu)}, links, parameters or {}, stop_time=stop, step_size=0.1,
              algorithm=algorithm, narrowing=narrowing)  # fmt: skip
    return path


def test_the_registry_knows_every_fmi3_type_and_refuses_a_clock_by_name():
    assert {types.of_fmi3(t).name for t in TYPES} == {*TYPES, "Real", "Integer"} - {"Float64", "Int32"}
    assert types.of_fmi3("Clock") is None
    assert types.TYPES["UInt64"].high == 2**64 - 1 and types.TYPES["Int8"].low == -128
    with pytest.raises(ValueError, match="outside the range of a UInt8"):
        types.TYPES["UInt8"].check(256)  # never wrapped to 0
    with pytest.raises(ValueError, match="not an integer"):
        types.TYPES["Int16"].check(1.5)  # never rounded


@pytest.mark.parametrize("src,dst,rule", [
    ("Float32", "Real", "exact"), ("Int16", "Integer", "exact"), ("UInt8", "Int16", "exact"),
    ("Integer", "Real", "exact"),
    ("UInt32", "Int64", "exact"), ("Real", "Float32", "narrowing"), ("Int64", "Integer", "narrowing"),
    ("UInt32", "Integer", "narrowing"), ("Int64", "Real", "narrowing"), ("Integer", "Float32", "narrowing"),
    ("Real", "Integer", None), ("String", "Real", None), ("Boolean", "Int8", None), ("Enumeration", "Integer", None),
])  # fmt: skip
def test_widening_is_exact_narrowing_is_named_and_the_rest_never_connects(src, dst, rule):
    assert types.connection(src, dst) == rule


def _name(t: str) -> str:
    return f"in_{t}"


@pytest.mark.parametrize("algorithm", ["jacobi"])
def test_every_fmi3_type_crosses_a_connection_both_ways(tmp_path, fmu, algorithm):
    # a.out_T -> b.in_T and b.out_T -> a.in_T for every type: a loop (out_T = in_T passes straight through), which
    # Jacobi steps by reading every output first, so at each point the two FMUs swap their values.
    links = [(x, f"out_{t}", y, f"in_{t}") for t in TYPES for x, y in (("a", "b"), ("b", "a"))]
    parameters = {"a": {_name(t): v for t, v in VALUES_A.items()}, "b": {_name(t): v for t, v in VALUES_B.items()}}
    out = tmp_path / "out"
    result = simulate(system(tmp_path / "both.ssd", fmu, links, parameters, algorithm=algorithm), out_dir=out,
                      record=[f"{c}.out_{t}" for c in "ab" for t in TYPES])  # fmt: skip
    for t in TYPES:
        a, b = AS_HELD.get(t, VALUES_A[t]), VALUES_B[t]
        # The initial exchange swaps once and the exchange at t0 after initialization swaps back: a holds its own.
        assert list(result[f"a.out_{t}"]) == [b, a, b, a], t
        assert list(result[f"b.out_{t}"]) == [a, b, a, b], t
    assert result["a.out_UInt64"].dtype == np.uint64 and result["a.out_Float32"].dtype == np.float32
    again = read_results(out)  # results.csv written and read back through the registry: every value as it was
    for name in result.dtype.names:
        assert list(again[name]) == list(result[name]), name


def test_exact_widenings_carry_every_value_unchanged(tmp_path, fmu):
    links = [("a", "out_Float32", "b", "in_Float64"), ("a", "out_Int8", "b", "in_Int16"),
             ("a", "out_UInt16", "b", "in_Int32"), ("a", "out_UInt32", "b", "in_Int64")]  # fmt: skip
    parameters = {"a": {"in_Float32": 0.1, "in_Int8": -128, "in_UInt16": 65535, "in_UInt32": 4294967295}}
    result = simulate(system(tmp_path / "wide.ssd", fmu, links, parameters),
                      record=["b.out_Float64", "b.out_Int16", "b.out_Int32", "b.out_Int64"])  # fmt: skip
    assert set(result["b.out_Float64"]) == {float(np.float32(0.1))}
    assert set(result["b.out_Int16"]) == {-128} and set(result["b.out_Int32"]) == {65535}
    assert set(result["b.out_Int64"]) == {4294967295}


@pytest.mark.parametrize("src,dst", [("Float64", "Float32"), ("Int64", "Int32"), ("UInt32", "Int32")])
def test_a_narrowing_connection_is_refused_at_load_naming_both_ends(tmp_path, fmu, src, dst):
    path = system(tmp_path / "narrow.ssd", fmu, [("a", f"out_{src}", "b", f"in_{dst}")])
    with pytest.raises(SystemFileError) as caught:
        simulate(path)
    text = str(caught.value)
    assert f"a.out_{src}" in text and f"b.in_{dst}" in text and "narrows" in text and "<Narrowing" in text
    assert caught.value.component == "b" and caught.value.variable == f"in_{dst}"


@pytest.mark.parametrize("src,dst,fits,too_big", [
    ("Float64", "Float32", 0.1, 1e39), ("Int64", "Int32", -2**31, 2**31), ("UInt32", "Int32", 2**31 - 1, 2**31),
    ("Int64", "Float64", 2**53, 2**53 + 1),
])  # fmt: skip
def test_an_asked_for_narrowing_carries_what_fits_and_stops_on_a_value_that_does_not(tmp_path, fmu, src, dst, fits,
                                                                                      too_big):  # fmt: skip
    link = ("a", f"out_{src}", "b", f"in_{dst}")
    asked = [f"a.out_{src} -> b.in_{dst}"]
    held = float(np.float32(fits)) if dst == "Float32" else fits
    ok = simulate(system(tmp_path / "fits.ssd", fmu, [link], {"a": {f"in_{src}": fits}}, narrowing=asked),
                  record=[f"b.out_{dst}"])  # fmt: skip
    column = ok[f"b.out_{dst}"]
    assert set(column.tolist()) == {held}
    with pytest.raises(CosimError, match="does not fit") as caught:
        simulate(system(tmp_path / "big.ssd", fmu, [link], {"a": {f"in_{src}": too_big}}, narrowing=asked))
    error = caught.value
    assert error.component == "b" and error.variable == f"in_{dst}" and error.time == 0.0
    assert "narrows" in str(error) and str(too_big) in str(error)


def test_arrays_of_two_shapes_connect_whole_and_element_wise_and_are_recorded_and_set_by_element(tmp_path, fmu):
    links = [("a", "v_out", "b", "v_in"), ("a", "m_out[2,3]", "b", "in_Float64")]
    parameters = {"a": {"v_in[2]": 10.0, "m_in[2,3]": 0.5}, "b": {"m_in[1,2]": -1.0}}
    out = tmp_path / "arrays"
    result = simulate(system(tmp_path / "arrays.ssd", fmu, links, parameters), out_dir=out,
                      record=["a.v_out", "b.v_out", "b.out_Float64", "b.m_out"])  # fmt: skip
    assert list(result.dtype.names[1:4]) == ["a.v_out[1]", "a.v_out[2]", "a.v_out[3]"]
    row = result[-1]
    assert [row[f"a.v_out[{i}]"] for i in (1, 2, 3)] == [2.0, 20.0, 6.0]  # v_in = 1 10 3
    assert [row[f"b.v_out[{i}]"] for i in (1, 2, 3)] == [4.0, 40.0, 12.0]  # 2 (2 v_in), connected whole
    assert row["b.out_Float64"] == 1.5  # a.m_out[2,3] = a.m_in[2,3] + 1, connected element-wise
    m = [[row[f"b.m_out[{i},{j}]"] for j in (1, 2, 3)] for i in (1, 2)]
    assert m == [[2.0, 0.0, 4.0], [5.0, 6.0, 7.0]]  # m_in = 1 -1 3 / 4 5 6 (row-major), one element set
    assert "b.m_out[1,2]" in read_results(out).dtype.names


def test_an_array_sized_by_a_structural_parameter_has_its_size_and_the_parameter_is_not_set(tmp_path, fmu):
    result = simulate(system(tmp_path / "s.ssd", fmu, [], {"a": {"s_in[3]": 5.0}}), record=["a.s_out"])
    assert [result[-1][f"a.s_out[{i}]"] for i in (1, 2, 3, 4)] == [0.0, 1.0, 7.0, 3.0]  # s_in[i] + (i - 1)
    with pytest.raises(ParameterError, match="structural parameter"):
        simulate(system(tmp_path / "n.ssd", fmu, [], {"a": {"n": 5}}))


def test_arrays_of_different_shapes_do_not_connect(tmp_path, fmu):
    with pytest.raises(SystemFileError, match="shapes differ"):
        simulate(system(tmp_path / "shape.ssd", fmu, [("a", "v_out", "b", "s_in")]))


def test_a_parameter_out_of_its_types_range_is_refused_never_wrapped(tmp_path, fmu):
    with pytest.raises(ParameterError, match="256 is outside the range of a UInt8"):
        simulate(system(tmp_path / "p.ssd", fmu, [], {"a": {"in_UInt8": 256}}))


def test_a_value_given_to_an_element_of_an_array_whose_other_element_is_connected_is_refused(tmp_path, fmu):
    """The master sets an input array whole once one of its elements is connected, the others at their start
    values: a value given to another element would hold only until the first exchange, so it is refused."""
    links = [("a", "out_Float64", "b", "v_in[1]")]
    with pytest.raises(ParameterError, match=r"b\.v_in\[2\] = 10\.0 cannot be held: b\.v_in\[1\] is connected"):
        simulate(system(tmp_path / "mixed.ssd", fmu, links, {"b": {"v_in[2]": 10.0}}))
    row = simulate(system(tmp_path / "wired.ssd", fmu, links), record=["b.v_out"])[-1]
    assert [row[f"b.v_out[{i}]"] for i in (2, 3)] == [4.0, 6.0]  # 2 v_in at the start values 2 and 3
