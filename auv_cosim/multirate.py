"""A controller sampled slower than the plant: DLISMC at 10, 20 and 50 ms with the plant at 10 ms.

The paper runs its controller at the plant's step. A real one samples slower; the engine's multirate
(``component_steps``, :mod:`orchestrator.algorithms`) steps the controller every k-th base step with its
inputs held between its samples, so the thrust it commands is held for k h: the zero-order hold of a
digital controller. :func:`multirate_study` runs the tuned DLISMC in Scene 1 at each controller step, and
writes a figure (tracking error and commanded thrust per rate) and its numbers (``multirate.csv``,
``multirate.json``) into a folder: ``auv-cosim multirate --out docs/reproduction/multirate``.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from orchestrator import RunSettings, run_system  # noqa: E402
from orchestrator.outputs import write_atomic  # noqa: E402

from .metrics import flatten, run_metrics, thrust_limit, tracking_errors  # noqa: E402
from .plots import save_figure  # noqa: E402
from .project import SYSTEMS_DIR  # noqa: E402
from .scenarios import Scenario  # noqa: E402

PLANT_STEP = 0.01
CONTROLLER_STEPS = (0.01, 0.02, 0.05)
FIGURE = "multirate_dlismc_scene1.png"
METRICS = ("position.rmse", "position.iae", "position.final_rms", "position.max_abs", "psi.rmse",
           "tau_u.chattering", "tau_u.effort", "tau_u.saturated_fraction")  # fmt: skip


def multirate_study(
    out_dir: str | Path,
    controller_steps: Sequence[float] = CONTROLLER_STEPS,
    stop_time: float = 100.0,
    scene: int = 1,
    preset: str = "tuned",
    systems_dir: Path = SYSTEMS_DIR,
) -> dict:
    """Run DLISMC (``preset``, ``scene``) with the controller stepping at each of ``controller_steps`` and
    every other block at 10 ms; write the figure, ``multirate.csv`` and ``multirate.json`` into ``out_dir``
    and return what the JSON holds (per controller step: status and the metrics of :data:`METRICS`)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = Scenario(scene, "dlismc", preset)
    runs, rows = {}, []
    for step in controller_steps:
        settings = RunSettings(stop_time=stop_time, step_size=PLANT_STEP, component_steps={"controller": step})
        run = run_system(scenario.system(systems_dir), settings=settings,
                         parameter_sets=scenario.parameter_sets(systems_dir))  # fmt: skip
        if run.error is not None:
            raise run.error
        runs[step] = run.results
        flat = flatten(run_metrics(run.results, thrust_limit(run.info)))
        rows.append({"controller_step": step, "status": run.status, **{m: flat[m] for m in METRICS}})
    _figure(runs, out / FIGURE, scenario)
    table = io.StringIO(newline="")
    writer = csv.DictWriter(table, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(out / "multirate.csv", table.getvalue())
    summary = {"scenario": scenario.name, "plant_step": PLANT_STEP, "stop_time": stop_time, "figure": FIGURE,
               "runs": rows}  # fmt: skip
    write_atomic(out / "multirate.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _figure(runs: dict[float, np.ndarray], path: Path, scenario: Scenario) -> None:
    """Three panels: the position error per rate; its difference from the fastest rate's; the yaw moment
    tau_r over the first 0.6 s, where the hold of each rate shows."""
    fig, (ax_e, ax_d, ax_t) = plt.subplots(3, 1, figsize=(8, 8.5))
    distances = {}
    for step, results in runs.items():
        err = tracking_errors(results)
        distances[step] = (err.time, np.sqrt(err.eta["x"] ** 2 + err.eta["y"] ** 2 + err.eta["z"] ** 2))
        label = f"controller every {step * 1e3:.0f} ms"
        ax_e.semilogy(err.time, np.maximum(distances[step][1], 1e-6), lw=1.0, label=label)
        early = err.time <= 0.6
        ax_t.step(err.time[early], err.tau["r"][early], where="post", lw=1.0, label=label)
    fastest = min(runs)
    for step, (t, d) in distances.items():
        if step != fastest:
            ax_d.plot(t, d - distances[fastest][1], lw=1.0, label=f"{step * 1e3:.0f} ms - {fastest * 1e3:.0f} ms",
                      color=ax_e.lines[list(runs).index(step)].get_color())  # fmt: skip
    ax_e.set_ylabel("position error |e| [m]")
    ax_e.set_title(f"DLISMC ({scenario.preset}), Scene {scenario.scene}: plant at {PLANT_STEP * 1e3:.0f} ms")
    ax_d.set_ylabel("|e| minus the fastest's [m]")
    ax_t.set_ylabel(r"commanded $\tau_r$ [N m]")
    ax_t.set_xlabel("time [s]")
    for ax in (ax_e, ax_d, ax_t):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax_d.set_xlabel("time [s]")
    ax_e.set_xlabel("time [s]")
    fig.tight_layout()
    save_figure(fig, path)
