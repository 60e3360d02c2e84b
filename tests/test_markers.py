"""The fast subset (``pytest -m "not slow"``) is chosen by tables in tests/conftest.py: each names modules that
exist, and every valgrind or cluster test is slow too."""

from __future__ import annotations

from pathlib import Path

import conftest

TESTS = Path(__file__).resolve().parent


def test_the_marker_tables_name_test_modules_that_exist():
    for table in (conftest.SLOW, conftest.VALGRIND, conftest.CLUSTER):
        assert [m for m in table if not (TESTS / m).is_file()] == []


def test_a_test_in_a_table_is_listed_and_one_outside_is_not():
    assert conftest._listed(conftest.CLUSTER, "test_sweep.py", "any_test")
    valgrind = "test_every_c_fmu_is_valgrind_clean_in_the_plain_c_host"
    assert conftest._listed(conftest.VALGRIND, "test_c_twins.py", valgrind)
    assert not conftest._listed(conftest.VALGRIND, "test_c_twins.py", "test_markers")
    assert not conftest._listed(conftest.SLOW, "test_markers.py", "test_this_module_is_in_the_fast_subset")


def test_this_module_is_in_the_fast_subset(request):
    assert "slow" not in {m.name for m in request.node.iter_markers()}
