"""The reproduction report's figures: the paper's figure set per preset and scene (drawn by ``compare``),
the roll error with and without compensation, the DLISMC's chattering, and the Monte Carlo box plots.
Paths are returned relative to the docs folder the report lives in."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from auv_cosim.plots import LINES, STYLE, save_figure  # noqa: E402
from auv_cosim.scenarios import PAPER_CONTROLLERS as CONTROLLERS  # noqa: E402
from auv_cosim.scenarios import PAPER_SCENES as SCENES  # noqa: E402
from auv_cosim.scenarios import PRESETS, gains_run, paper_gains_note  # noqa: E402

DATA_DIR = "reproduction"


def copy_scene_figures(out: Path, docs: Path) -> dict[str, dict[str, list[str]]]:
    """Copy compare's figures under DOCS/reproduction/<preset>/scene<k>/; paths relative to DOCS."""
    figures: dict[str, dict[str, list[str]]] = {}
    for preset in PRESETS:
        for scene in SCENES:
            target = docs / DATA_DIR / preset / f"scene{scene}"
            target.mkdir(parents=True, exist_ok=True)
            names = []
            for png in sorted((out / preset / f"scene{scene}").glob("fig*.png")):
                shutil.copyfile(png, target / png.name)
                names.append((target / png.name).relative_to(docs).as_posix())
            figures.setdefault(preset, {})[str(scene)] = names
    return figures


def roll_figures(ablation_results: Sequence[tuple], docs: Path) -> list[str]:
    """Roll error with and without compensation (propeller reaction torque), per scene, every controller."""
    paths = []
    for scene in SCENES:
        fig, axes = plt.subplots(len(PRESETS), 1, figsize=(10, 2.75 * len(PRESETS)), sharex=True)
        for ax, preset in zip(axes, PRESETS, strict=True):
            for run, result in ablation_results:
                f = dict(run.factors)
                if run.study != "reaction_torque" or run.case.scene != scene or f["mode"] != "propeller":
                    continue
                # every controller in every panel: a controller without the preset runs its paper gains there
                if run.case.preset != gains_run(run.case.controller, preset):
                    continue
                name = CONTROLLERS[run.case.controller]
                label = f"{name}, compensation {'on' if f['compensation'] else 'off'}"
                style = LINES.get(name, {})
                ax.plot(result["time"], result["roll_error"], "-" if f["compensation"] else ":",
                        color=STYLE[name], lw=style.get("lw", 1.0) * 0.6, zorder=style.get("zorder", 3),
                        label=label)  # fmt: skip
            ax.set_ylabel(r"$e_\phi$ [rad]")
            ax.set_title(f"Roll error under the propeller's reaction torque; Scene {scene}, {preset} presets"
                         + paper_gains_note(preset), fontsize=9)  # fmt: skip
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        path = docs / DATA_DIR / "ablation" / f"roll_compensation_scene{scene}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        save_figure(fig, path)
        paths.append(path.relative_to(docs).as_posix())
    return paths


def chattering_figure(out: Path, docs: Path, stop_time: float) -> str:
    """tau_u and tau_q of every controller over a short window of Scene 1, one column per preset (``paper``,
    ``tuned``, ``auto``): the DLISMC's relay beside the others' smooth thrust."""
    from orchestrator import read_results

    start = 0.5 * stop_time
    width = min(2.0, 0.1 * stop_time)
    fig, axes = plt.subplots(2, len(PRESETS), figsize=(5 * len(PRESETS), 5), sharex=True)
    for col, preset in enumerate(PRESETS):
        for kind, label in CONTROLLERS.items():
            folder = out / preset / "scene1" / kind
            if not (folder / "results.csv").is_file():
                continue
            r = read_results(folder)
            window = (r["time"] >= start) & (r["time"] <= start + width)
            for row, axis in enumerate(("u", "q")):
                axes[row, col].step(r["time"][window], r[f"controller.tau_{axis}"][window], where="post",
                                    color=STYLE[label], lw=0.9, label=label)  # fmt: skip
        for row, axis in enumerate(("u", "q")):
            axes[row, col].set_ylabel(rf"$\tau_{axis}$ [{'N' if axis == 'u' else 'N m'}]")
            axes[row, col].grid(alpha=0.3)
        axes[0, col].set_title(f"{preset} presets{paper_gains_note(preset)}; Scene 1, "
                               f"t in [{start:g}, {start + width:g}] s", fontsize=9)  # fmt: skip
        axes[0, col].legend(fontsize=7, loc="upper right")
        axes[-1, col].set_xlabel("time [s]")
    fig.tight_layout()
    path = docs / DATA_DIR / "chattering_scene1.png"
    save_figure(fig, path)
    return path.relative_to(docs).as_posix()


def tuning_figure(figure: Path, docs: Path) -> str:
    """The tuning's convergence plot (``auv-cosim tune``) copied under DOCS/reproduction/."""
    target = docs / DATA_DIR / "tuning_convergence.png"
    shutil.copyfile(figure, target)
    return target.relative_to(docs).as_posix()


def monte_carlo_figure(results: Path, docs: Path) -> str:
    """The study's box plots (``auv-cosim sweep-plot``) under DOCS/reproduction/."""
    from auv_cosim.sweep_plots import box_plots

    png, md = box_plots(results, docs / DATA_DIR, ["position.iae", "position.final_rms", "phi.rmse", "phi.final_rms"],
                        log=None)  # fmt: skip
    md.unlink()  # the report holds the table
    return png.relative_to(docs).as_posix()
