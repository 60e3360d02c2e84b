"""The examples a user starts from run, so they cannot rot: the notebook (executed with nbclient), the two
scripts and the example test of a received FMU (each on short horizons, writing only into tmp_path)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def built(fmu_paths):
    """Every FMU the examples use, the C disturbance included (by the command a user runs)."""
    from auv_cosim.cli import main

    assert main(["build", "-q"]) == 0
    return fmu_paths


def run(tmp_path: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    """A Python process in tmp_path (so relative outputs land there), without bytecode files."""
    environment = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run([sys.executable, *args], cwd=tmp_path, capture_output=True, text=True, env=environment,
                          timeout=600)  # fmt: skip


def test_the_notebook_runs_scene_1_changes_a_gain_swaps_the_c_disturbance_and_plots(built, monkeypatch, tmp_path):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("EXAMPLE_STOP_TIME", "3")  # the kernel inherits this process's environment
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    notebook = nbformat.read(EXAMPLES / "scene1.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in notebook.cells if c.cell_type == "code")  # committed without outputs
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()  # fmt: skip
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs]
    text = "".join(o.get("text", "") for o in outputs)
    assert "301 points, t = 0 ... 3 s" in text
    assert "largest difference of the pose between the Python and the C disturbance: 0" in text
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the figure
    assert not any(o.output_type == "error" for o in outputs)
    assert list(tmp_path.iterdir()) == []  # it wrote nothing where it ran


def test_the_gain_sweep_script_prints_one_row_per_gain_and_draws_them(built, tmp_path):
    proc = run(tmp_path, str(EXAMPLES / "gain_sweep.py"), "--values", "300", "800", "--stop-time", "2",
               "--plot", "kp.png")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split()[:2] == ["Kp_x", "[N/m]"] and [line.split()[0] for line in lines[1:3]] == ["300.0", "800.0"]
    assert (tmp_path / "kp.png").stat().st_size > 10_000


def test_the_foreign_fmu_script_runs_the_c_disturbance_in_the_loop_with_the_same_trajectory(built, tmp_path):
    proc = run(tmp_path, str(EXAMPLES / "foreign_fmu_in_system.py"), "--stop-time", "2")
    assert proc.returncode == 0, proc.stderr
    assert "max |plant.x (with DisturbanceC.fmu) - plant.x (original)| = 0\n" in proc.stdout
    assert (tmp_path / "results" / "foreign" / "dlismc_DisturbanceC.ssd").is_file()
    assert (tmp_path / "results" / "foreign" / "run" / "results.csv").is_file()


def test_the_example_test_of_a_received_fmu_passes(built, tmp_path):
    proc = run(tmp_path, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(tmp_path),
               str(EXAMPLES / "test_foreign_fmu.py"))  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "7 passed" in proc.stdout and "skipped" not in proc.stdout
