"""Observers choose what they record (``Observer.variables``): in one run of real FMUs, two observers recording
different variables each get exactly theirs, with the values a run recording everything has."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from systems_for_tests import loop_system

from orchestrator.errors import CosimError
from orchestrator.execution import simulate
from orchestrator.observers import CsvRecorder, MemoryRecorder


@pytest.mark.parametrize("component_steps", [None, {"gain2": 0.2}], ids=["single-rate", "multirate"])
def test_two_observers_recording_different_variables_each_get_exactly_theirs(tmp_path, blocks, component_steps):
    system = loop_system(tmp_path / "loop.ssd", blocks, gains=(-0.5, 2.0), stop=2.0)
    everything = simulate(system, record=["*"], component_steps=component_steps)
    gains = MemoryRecorder(variables=["gain*.y"])
    mixed = MemoryRecorder(variables=["gain2.count_out", "integrator.x"])  # Integer and Real: a list row
    csv_path = tmp_path / "gain1.csv"
    default = simulate(system, record=["integrator.x"], component_steps=component_steps,
                       observers=[gains, mixed, CsvRecorder(csv_path, variables=["gain1.y"])])  # fmt: skip
    assert default.dtype.names == ("time", "integrator.x")  # RunSettings.record stays the default's
    assert gains.columns == ["gain1.y", "gain2.y"] and mixed.columns == ["integrator.x", "gain2.count_out"]
    assert mixed.kinds == ["Real", "Integer"]
    ours, theirs = gains.result(), mixed.result()
    assert ours.dtype.names == ("time", "gain1.y", "gain2.y")
    assert theirs.dtype.names == ("time", "integrator.x", "gain2.count_out")
    assert theirs["gain2.count_out"].dtype == everything["gain2.count_out"].dtype and theirs["gain2.count_out"][-1] == 2
    for result in (default, ours, theirs):
        np.testing.assert_array_equal(result["time"], everything["time"])
        for name in result.dtype.names:
            np.testing.assert_array_equal(result[name], everything[name])
    with open(csv_path) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", "gain1.y"]
    assert [float(r[1]) for r in rows[1:]] == list(everything["gain1.y"])


def test_an_observer_whose_pattern_matches_nothing_is_named(tmp_path, blocks):
    system = loop_system(tmp_path / "loop.ssd", blocks, stop=0.5)
    with pytest.raises(CosimError, match=r"observer MemoryRecorder: recorded variable pattern\(s\) match no variable: "
                       r"gain1\.yy"):  # fmt: skip
        simulate(system, observers=[MemoryRecorder(variables=["gain1.yy"])])
