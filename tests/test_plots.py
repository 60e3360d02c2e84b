"""The figure set: every axis says its quantity and unit, the velocity figures plot what they say (nu - nu_d
against the controller's own virtual velocity), a chattering controller does not hide the others, and
`auv-cosim plot` writes beside the results it reads."""

from __future__ import annotations

import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PolyCollection

from auv_core.control.common import REFERENCE
from auv_core.params import STATE_NAMES
from auv_cosim.cli import main
from auv_cosim.compare import compare
from auv_cosim.metrics import tracking_errors
from auv_cosim.plots import figure_set
from auv_cosim.verification.monolithic import closed_loop
from orchestrator.results import read_results

STOP = 100.0
UNITS = {"position_error": ["m"] * 3, "attitude_error": ["rad"] * 3, "linear_velocity_error": ["m/s"] * 3,
         "angular_velocity_error": ["rad/s"] * 3, "control_input": ["N"] * 3 + ["N m"] * 3,
         "reaction_torque": ["N m"]}  # fmt: skip


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def matrix(tmp_path_factory, fmu_paths):
    out = tmp_path_factory.mktemp("plots")
    outcomes = compare(out, scenes=(1,), presets=("paper", "tuned"), stop_time=STOP, jobs=2, plots=False, log=None)
    assert all(o.status == "completed" for o in outcomes)
    return out


def runs(matrix, preset):
    return {label: read_results(matrix / preset / "scene1" / kind)
            for kind, label in (("dlismc", "DLISMC"), ("pid", "PID"), ("dlpid", "DLPID"))}  # fmt: skip


def kind_of(stem: str) -> str:
    return re.sub(r"^fig\d+b?_", "", stem).removesuffix("_vs_reference")


def test_every_axis_of_every_figure_has_its_quantity_and_unit(matrix):
    figures = figure_set(runs(matrix, "paper"), 1, "paper gains")
    assert len(figures) == 9 and len({int(s[3:5]) for s in figures}) == 7  # Figs. 7-13, two for 10 and 11
    for stem, fig in figures.items():
        axes = fig.get_axes()
        title = axes[0].get_title()
        assert title.startswith(f"Fig. {int(stem[3:5])}:") and "Scene 1, paper gains" in title, title
        assert not re.search(r"\)\s*\(", title), f"doubled parentheses: {title}"
        if kind_of(stem) == "trajectory":
            assert [axes[0].get_xlabel(), axes[0].get_ylabel(), axes[0].get_zlabel()] == [
                "x [m]",
                "y [m]",
                "z [m], down",
            ]
            continue
        units = [re.fullmatch(r".+ \[(.+)\]", ax.get_ylabel()).group(1) for ax in axes]
        assert units == UNITS[kind_of(stem)], stem
        assert axes[-1].get_xlabel() == "time [s]", stem
        plt.close(fig)


def test_the_velocity_loop_figures_plot_nu_minus_the_controllers_virtual_velocity(matrix):
    results = read_results(matrix / "tuned" / "scene1" / "dlpid")
    errors = tracking_errors(results)
    for a in "uvwpqr":
        assert np.array_equal(errors.nu_d[a], results[f"plant.{a}"] - results[f"controller.{a}_d"])
    # The recorded u_d ... r_d are the controller's nu_d at each sample: its core, fed with the inputs the
    # master delivered, gives them bit for bit.
    core = closed_loop("dlpid", "tuned", 1, {}).make_controller()
    measured = np.column_stack([results[f"plant.{n}"] for n in STATE_NAMES])
    reference = np.column_stack([results[f"reference.{n}"] for n in REFERENCE])
    for n, t in enumerate(results["time"]):
        core.output(float(t), measured[n].tolist(), reference[n].tolist())
        assert list(core.virtual_velocity) == [results[f"controller.{a}_d"][n] for a in "uvwpqr"]
        core.commit(0.01)
    # It is not the error against the reference's body velocity, which the b figures show.
    assert np.max(np.abs(errors.nu_d["v"] - errors.nu["v"])) > 1e-3
    figures = figure_set(runs(matrix, "tuned"), 1)
    virtual = figures["fig10_linear_velocity_error"]
    against_reference = figures["fig10b_linear_velocity_error_vs_reference"]
    ax = virtual.get_axes()[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert set(lines) == {"DLISMC", "DLPID"}  # the PID has no virtual velocity ...
    assert "PID: no virtual velocity" in ax.figure.get_axes()[-1].texts[0].get_text()  # ... and the figure says so
    assert np.array_equal(lines["DLPID"].get_ydata(), errors.nu_d["u"])
    assert {line.get_label() for line in against_reference.get_axes()[0].get_lines()} == {"DLISMC", "PID", "DLPID"}
    assert r"\nu - \nu_d" in ax.get_title() and r"J(\eta)^{-1}" in against_reference.get_axes()[0].get_title()


def test_a_chattering_controller_is_drawn_as_its_band_under_the_others_lines(matrix):
    fig = figure_set(runs(matrix, "paper"), 1)["fig12_control_input"]
    ax = fig.get_axes()[0]  # tau_u
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 1  # the DLISMC's relay (with the paper's gains) as a min-max band ...
    labels = {line.get_label(): line for line in ax.get_lines()}
    assert any(label.startswith("DLISMC (chatters") for label in labels)
    pid = labels["PID"]  # ... the PID at full resolution, drawn above it
    assert len(pid.get_xdata()) == round(STOP / 0.01) + 1 and pid.get_zorder() > bands[0].get_zorder()


def test_plot_writes_beside_the_results_it_reads_one_file_per_figure(matrix, tmp_path, capsys):
    run = matrix / "paper" / "scene1" / "pid"
    before = set((matrix / "paper" / "scene1").iterdir())
    assert main(["plot", str(run)]) == 0
    written = [line.removeprefix("wrote ") for line in capsys.readouterr().out.splitlines()]
    assert len(written) == 9 and len(set(written)) == 9
    assert {p.rsplit("/", 1)[0] for p in written} == {str(run)}  # into the run folder, not its parent
    assert set((matrix / "paper" / "scene1").iterdir()) == before
    assert main(["plot", str(matrix), "--out", str(tmp_path / "figs")]) == 0
    written = [line.removeprefix("wrote ") for line in capsys.readouterr().out.splitlines()]
    assert len(written) == len(set(written)) == 2 * 9  # two scene folders (paper, tuned), nothing overwritten
    for preset in ("paper", "tuned"):
        assert len(list((tmp_path / "figs" / preset / "scene1").glob("fig*.png"))) == 9
