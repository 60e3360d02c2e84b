"""docs/EXTENDING.md's worked example, followed in a temporary copy of the project: a new controller (a
computed-torque PD in Python with its FMU), a new scene, a controller FMU of another toolchain in the loop.

The files and commands come from the page itself (``# file:`` and ``# append to:`` blocks, ``sh`` blocks), so
the page cannot drift from what runs; the runs are cut to a few seconds of simulated time.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "EXTENDING.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
SIMULATED = "3"  # seconds of simulated time instead of the page's 40
IGNORE = shutil.ignore_patterns(".venv", ".git", "build", "results", "tests", "__pycache__", "*.egg-info",
                                ".pytest_cache", "reproduction")  # fmt: skip


def follow_page(project: Path) -> list[str]:
    """Write the page's file blocks into ``project``; return its shell commands, in order."""
    commands = []
    for language, body in BLOCK.findall(PAGE.read_text()):
        first, _, rest = body.partition("\n")
        if first.startswith("# file: "):
            path = project / first.removeprefix("# file: ").strip()
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(rest)
        elif first.startswith("# append to: "):
            path = project / first.removeprefix("# append to: ").strip()
            path.write_text(path.read_text() + rest)
        elif language == "sh":
            commands += [line for line in body.splitlines() if line.strip() and not line.startswith("#")]
    return commands


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_the_worked_example_adds_a_controller_and_a_scene_that_compare_runs(tmp_path):
    project = tmp_path / "project"
    shutil.copytree(ROOT, project, ignore=IGNORE)
    commands = follow_page(project)
    assert len(commands) == 5, commands
    env = {**os.environ, "PYTHONPATH": str(project), "PYTHONDONTWRITEBYTECODE": "1"}
    prelude = f'auv-cosim() {{ "{sys.executable}" -m auv_cosim.cli "$@"; }}\nset -e\n'
    script = prelude + "\n".join(c.replace("--stop-time 40", f"--stop-time {SIMULATED}") for c in commands)
    proc = subprocess.run(["bash", "-c", script], cwd=project, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]

    # The registries made it known everywhere: its system and parameter files, the command line's choices.
    assert (project / "systems" / "ctpd.ssd").is_file()
    assert (project / "systems" / "parameters" / "ctpd_paper.ssv").is_file()
    assert (project / "systems" / "parameters" / "scene3.ssv").is_file()
    assert not (project / "systems" / "c" / "ctpd.ssd").exists()  # no C twin: no loop in systems/c
    helptext = subprocess.run([sys.executable, "-m", "auv_cosim.cli", "compare", "--help"], cwd=project, env=env,
                              capture_output=True, text=True).stdout  # fmt: skip
    assert "dlpid ctpd" in helptext and "1 2 3" in helptext

    # compare ran the four runs to the end; the CT-PD with its paper gains (it has no tuned preset).
    out = project / "results" / "ctpd"
    rows = read_csv(out / "metrics.csv")
    runs = {(r["scene"], r["controller"], r["gains"], r["status"]) for r in rows}
    assert runs == {("1", "DLISMC", "tuned", "completed"), ("3", "DLISMC", "tuned", "completed"),
                    ("1", "CT-PD", "paper", "completed"), ("3", "CT-PD", "paper", "completed")}  # fmt: skip
    ctpd = read_csv(out / "tuned" / "scene3" / "ctpd" / "results.csv")
    assert abs(float(ctpd[-1]["time"]) - float(SIMULATED)) < 1e-9
    assert float(ctpd[-1]["reference.x_d"]) == 10.0 + 0.5 * float(SIMULATED)  # Scene 3 of the page
    assert (out / "tuned" / "scene3" / "fig01_trajectory.png").is_file()  # a scene of its own: figures from 1
    assert (out / "tuned" / "scene1" / "fig07_trajectory.png").is_file()
    # The CT-PD's model cancels the plant's (the same standin vehicle): the depth follows the dive closely.
    error = max(abs(float(r["plant.z"]) - float(r["reference.z_d"])) for r in ctpd)
    assert error < 0.05, error

    # The loop with the C controller (no Python inside, as a foreign FMU) equals the Python loop bit for bit.
    foreign = read_csv(project / "results" / "foreign" / "results.csv")
    python = read_csv(out / "tuned" / "scene1" / "dlismc" / "results.csv")
    assert len(foreign) == len(python)
    for a, b in zip(foreign, python, strict=True):
        assert [a[f"plant.{n}"] for n in ("x", "y", "z", "psi")] == [b[f"plant.{n}"] for n in ("x", "y", "z", "psi")]
