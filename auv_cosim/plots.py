"""The paper's figure set for one scene (Figures 7-13 for Scene 1, 14-20 for Scene 2) from saved runs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auv_core.names import AXES, COORDINATES, FORCE_UNITS, UNITS  # noqa: E402

from .metrics import tracking_errors  # noqa: E402

FIRST_FIGURE = {1: 7, 2: 14}
FIGURES = ("trajectory", "position_error", "attitude_error", "linear_velocity_error", "angular_velocity_error",
           "control_input", "reaction_torque")  # fmt: skip
STYLE = {"DLISMC": "tab:red", "PID": "tab:blue", "DLPID": "tab:green"}
GREEK = {"phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}


def _label(name: str) -> str:
    return f"${GREEK.get(name, name)}$"


def _color(label: str) -> str | None:
    return next((c for k, c in STYLE.items() if label.upper().startswith(k)), None)


def _panels(t_series, names, ylabel, title, path):
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names)), sharex=True)
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        for label, (t, series) in t_series.items():
            ax.plot(t, series[name], label=label, color=_color(label), lw=1.0)
        ax.set_ylabel(f"{ylabel(name)} [{UNITS.get(name, FORCE_UNITS.get(name, ''))}]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[0].legend(loc="upper right", fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def scene_figures(
    runs: Mapping[str, np.ndarray], scene: int, out_dir: str | Path, title_suffix: str = ""
) -> list[Path]:
    """Write the seven figures of ``scene`` for the runs (label -> recorded results); return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    first = FIRST_FIGURE.get(scene, 7)
    paths = [out_dir / f"fig{first + k:02d}_{name}.png" for k, name in enumerate(FIGURES)]
    errors = {label: tracking_errors(r) for label, r in runs.items()}
    suffix = f" ({title_suffix})" if title_suffix else ""

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    any_run = next(iter(runs.values()))
    ax.plot(
        any_run["reference.x_d"], any_run["reference.y_d"], any_run["reference.z_d"], "k--", lw=1.2, label="reference"
    )
    for label, r in runs.items():
        ax.plot(r["plant.x"], r["plant.y"], r["plant.z"], label=label, color=_color(label), lw=1.0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m] (down)")
    ax.invert_zaxis()
    ax.set_title(f"Fig. {first}: tracking trajectory, Scene {scene}{suffix}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)

    series = {label: (e.time, e.eta) for label, e in errors.items()}
    _panels(
        series,
        COORDINATES[:3],
        lambda n: f"$e_{n}$",
        f"Fig. {first + 1}: position error (inertial frame){suffix}",
        paths[1],
    )
    _panels(
        series, COORDINATES[3:], lambda n: f"$e_{{{GREEK[n]}}}$", f"Fig. {first + 2}: attitude error{suffix}", paths[2]
    )
    series = {label: (e.time, e.nu) for label, e in errors.items()}
    _panels(
        series,
        AXES[:3],
        lambda n: f"$e_{n}$",
        f"Fig. {first + 3}: linear velocity error (body frame){suffix}",
        paths[3],
    )
    _panels(
        series,
        AXES[3:],
        lambda n: f"$e_{n}$",
        f"Fig. {first + 4}: angular velocity error (body frame){suffix}",
        paths[4],
    )
    series = {label: (e.time, e.tau) for label, e in errors.items()}
    _panels(series, AXES, lambda n: rf"$\tau_{n}$", f"Fig. {first + 5}: control input{suffix}", paths[5])

    fig, ax = plt.subplots(figsize=(8, 3))
    for label, e in errors.items():
        if e.reaction_torque is not None:
            ax.plot(e.time, e.reaction_torque, label=label, color=_color(label), lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("$T_f$ [N m]")
    ax.set_title(f"Fig. {first + 6}: reaction torque{suffix}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths[6], dpi=110)
    plt.close(fig)
    return paths
