"""The paper's figure set for one scene (Figures 7-13 for Scene 1, 14-20 for Scene 2) from saved runs.

:func:`figure_set` builds the figures (matplotlib ``Figure`` objects, so a test can read their axes);
:func:`scene_figures` writes them, one PNG per figure. Two figures per velocity: the paper's Figures 10-11
(17-18) show the velocity loop's error nu - nu_d against the controller's own virtual velocity nu_d, which
only the dual-loop controllers have (``fig10_...``); ``fig10b_...`` shows nu - J(eta)^-1 eta_d_dot, the
error against the body velocity that follows the reference exactly, for every controller.

A signal that chatters (it jumps across its range several times a second, as the DLISMC's thrust with the
paper's gains does) is drawn as its 1-s min-max band and mean, under the other controllers' lines, so it
does not hide them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from auv_core.names import AXES, COORDINATES, FORCE_UNITS, UNITS  # noqa: E402

from .metrics import Errors, tracking_errors  # noqa: E402
from .scenarios import COLORS, SCENES, first_figure  # noqa: E402

FIRST_FIGURE = {scene: first_figure(scene) for scene in SCENES}
"""The paper's number of each scene's first figure (``first_figure`` of scenes.toml; 1 for a scene of your own)."""
STYLE = dict(COLORS)
"""Controller label -> colour, from the registry (``color`` in controllers.toml)."""
LINES = {"DLISMC": {"ls": "-", "lw": 2.4, "marker": "o", "zorder": 3},
         "PID": {"ls": "--", "lw": 1.3, "marker": "s", "zorder": 4},
         "DLPID": {"ls": ":", "lw": 1.6, "marker": "^", "zorder": 5}}  # fmt: skip
"""Line style, width, marker and drawing order per controller of the paper (a controller of your own draws a
thin solid line on top): the widest line underneath, so that two controllers whose curves coincide (the DLISMC
under the DLPID with the `auto` gains) both stay visible."""
MARKERS = 12
"""Markers per curve (spread evenly), so that a reader can tell the lines apart in print."""
GREEK = {"phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}
CHATTER_JUMPS = 2.0
"""A series chatters when it jumps (see :func:`chatters`) more often than this per second."""
ENVELOPE_WINDOW = 1.0
"""Width (s) of the windows of a chattering series' min-max band."""


def unit_label(unit: str) -> str:
    """A unit as a figure shows it: ``N.m`` as ``N m``."""
    return unit.replace(".", " ")


def _symbol(name: str) -> str:
    return GREEK.get(name, name)


def _color(label: str) -> str | None:
    return next((c for k, c in STYLE.items() if label.upper().startswith(k)), None)


def _line(label: str, n: int) -> dict:
    """Matplotlib keywords of the curve of ``label`` with ``n`` points (colour, style, markers, order)."""
    style = next((v for k, v in LINES.items() if label.upper().startswith(k)), {"ls": "-", "lw": 1.0, "zorder": 3})
    out = {"color": _color(label), **style, "markersize": 4, "markevery": max(1, n // MARKERS)}
    if out.get("marker"):
        out["markerfacecolor"] = "none"
    return out


def chatters(t: np.ndarray, y: np.ndarray) -> bool:
    """Whether ``y`` jumps by more than 10 % of its range from one sample to the next more than
    :data:`CHATTER_JUMPS` times per second on average (a relay switches at every such jump; a smooth
    signal almost never has one)."""
    if len(t) < 3 or t[-1] <= t[0]:
        return False
    span = float(np.max(y) - np.min(y))
    jumps = int(np.count_nonzero(np.abs(np.diff(y)) > 0.1 * span))
    return span > 0 and jumps / (t[-1] - t[0]) > CHATTER_JUMPS


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """Centre time, min, max and mean of ``y`` over consecutive windows of :data:`ENVELOPE_WINDOW`."""
    h = float(np.median(np.diff(t)))
    n = max(1, int(round(ENVELOPE_WINDOW / h)))
    k = len(y) // n
    if k < 2:
        return t, y, y, y
    blocks = y[: k * n].reshape(k, n)
    centres = t[: k * n].reshape(k, n).mean(axis=1)
    return centres, blocks.min(axis=1), blocks.max(axis=1), blocks.mean(axis=1)


def _plot_series(ax, t, y, label: str) -> None:
    colour = _color(label)
    if chatters(t, y):
        c, lo, hi, mean = _envelope(t, y)
        # A light band underneath everything, its edges drawn, so that the curves inside it stay visible.
        ax.fill_between(c, lo, hi, color=colour, alpha=0.1, lw=0, zorder=1)
        ax.plot(c, lo, color=colour, lw=0.5, alpha=0.6, zorder=2)
        ax.plot(c, hi, color=colour, lw=0.5, alpha=0.6, zorder=2)
        ax.plot(c, mean, color=colour, lw=0.8, ls="-.", zorder=2,
                label=f"{label} (chatters: {ENVELOPE_WINDOW:g}-s min-max band and mean)")  # fmt: skip
    else:
        ax.plot(t, y, label=label, **_line(label, len(t)))


def _panels(series: Mapping[str, tuple[np.ndarray, Mapping[str, np.ndarray]]], names: Sequence[str],
            symbol, units: Mapping[str, str], title: str, note: str = "") -> Figure:  # fmt: skip
    """One panel per name, one line (or band) per run; y label ``symbol(name) [unit]``, x label time [s]."""
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, names, strict=True):
        for label, (t, values) in series.items():
            _plot_series(ax, t, values[name], label)
        ax.set_ylabel(f"{symbol(name)} [{unit_label(units[name])}]")
        ax.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=9, pad=22 if series else 6)
    if series:  # above the top panel, off the data
        axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(series), fontsize=7, frameon=False)
    if note:
        axes[-1].annotate(note, xy=(0.01, 0.03), xycoords="axes fraction", fontsize=7, color="0.3")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def _title(number: int, what: str, scene: int, suffix: str) -> str:
    return f"Fig. {number}: {what}\nScene {scene}" + (f", {suffix}" if suffix else "")


def figure_set(runs: Mapping[str, np.ndarray], scene: int, title_suffix: str = "") -> dict[str, Figure]:
    """The figures of ``scene`` for the runs (label -> recorded results), by file stem (``fig07_trajectory``)."""
    first = FIRST_FIGURE.get(scene, first_figure(scene))
    errors: dict[str, Errors] = {label: tracking_errors(r) for label, r in runs.items()}
    figures: dict[str, Figure] = {}

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    any_run = next(iter(runs.values()))
    ax.plot(any_run["reference.x_d"], any_run["reference.y_d"], any_run["reference.z_d"], "k--", lw=1.2,
            label="reference")  # fmt: skip
    for label, r in runs.items():
        ax.plot(r["plant.x"], r["plant.y"], r["plant.z"], label=label, **_line(label, len(r)))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m], down")
    ax.invert_zaxis()
    ax.set_title(_title(first, "tracking trajectory", scene, title_suffix), fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    figures[f"fig{first:02d}_trajectory"] = fig

    eta = {label: (e.time, e.eta) for label, e in errors.items()}
    figures[f"fig{first + 1:02d}_position_error"] = _panels(
        eta, COORDINATES[:3], lambda n: f"$e_{n}$", UNITS,
        _title(first + 1, r"position error $\eta - \eta_d$, inertial frame", scene, title_suffix),
    )  # fmt: skip
    figures[f"fig{first + 2:02d}_attitude_error"] = _panels(
        eta, COORDINATES[3:], lambda n: f"$e_{{{_symbol(n)}}}$", UNITS,
        _title(first + 2, "attitude error, inertial frame", scene, title_suffix),
    )  # fmt: skip

    virtual = {label: (e.time, e.nu_d) for label, e in errors.items() if e.nu_d is not None}
    without = [label for label, e in errors.items() if e.nu_d is None]
    note = f"{', '.join(without)}: no virtual velocity (single loop), not shown" if without else ""
    reference = {label: (e.time, e.nu) for label, e in errors.items()}
    for k, (axes_names, kind) in enumerate(((AXES[:3], "linear"), (AXES[3:], "angular"))):
        number = first + 3 + k
        figures[f"fig{number:02d}_{kind}_velocity_error"] = _panels(
            virtual, axes_names, lambda n: rf"${_symbol(n)} - {_symbol(n)}_d$", UNITS,
            _title(number, rf"{kind} velocity-loop error $\nu - \nu_d$, body frame ($\nu_d$: the controller's "
                           "virtual velocity)", scene, title_suffix), note,
        )  # fmt: skip
        figures[f"fig{number:02d}b_{kind}_velocity_error_vs_reference"] = _panels(
            reference, axes_names, lambda n: rf"${_symbol(n)} - {_symbol(n)}_{{ref}}$", UNITS,
            _title(number, rf"{kind} velocity error $\nu - J(\eta)^{{-1}}\dot\eta_d$, body frame", scene,
                   title_suffix),
        )  # fmt: skip

    tau = {label: (e.time, e.tau) for label, e in errors.items()}
    figures[f"fig{first + 5:02d}_control_input"] = _panels(
        tau, AXES, lambda n: rf"$\tau_{n}$", FORCE_UNITS,
        _title(first + 5, "control input (commanded thrust)", scene, title_suffix),
    )  # fmt: skip

    fig, ax = plt.subplots(figsize=(8, 3))
    for label, e in errors.items():
        if e.reaction_torque is not None:
            _plot_series(ax, e.time, e.reaction_torque, label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("$T_f$ [N m]")
    ax.set_title(_title(first + 6, "reaction torque on the roll axis", scene, title_suffix), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    figures[f"fig{first + 6:02d}_reaction_torque"] = fig
    return figures


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` through a private temporary file renamed over it (never through a
    link planted there: :func:`orchestrator.outputs.write_atomic`), then close it."""
    import io

    from orchestrator.outputs import write_atomic

    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    write_atomic(path, buffer.getvalue())
    return Path(path)


def scene_figures(
    runs: Mapping[str, np.ndarray], scene: int, out_dir: str | Path, title_suffix: str = ""
) -> list[Path]:
    """Write the figures of ``scene`` for the runs (label -> recorded results) into ``out_dir``, one PNG
    each; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, fig in figure_set(runs, scene, title_suffix).items():
        paths.append(save_figure(fig, out_dir / f"{stem}.png"))
    return paths


def _run_identity(run: Path, info: Mapping) -> tuple[str, str | None]:
    """The label of a saved run (its controller, and its folder name when that says more) and its gain preset
    (from the ``<controller>_<preset>.ssv`` parameter set it ran with, if any)."""
    from .scenarios import CONTROLLERS

    kind = Path(str(info.get("system", run.name))).stem
    label = CONTROLLERS.get(kind, run.name)
    if run.name != kind and label != run.name:
        label = f"{label} ({run.name})"
    presets = [Path(str(p)).stem.removeprefix(f"{kind}_") for p in info.get("parameter_sets", [])
               if Path(str(p)).stem.startswith(f"{kind}_")]  # fmt: skip
    return label, presets[-1] if presets else None


def plot_results(root: str | Path, out: str | Path | None = None) -> list[Path]:
    """The figure set of every scene's runs under ``root`` (a run folder, or a folder of run folders such as
    ``compare``'s output); return the paths written.

    Runs are grouped by the folder that holds them (a run folder given on its own is its own group) and by
    scene. The figures go beside the results, into that folder, or under ``out`` in the same relative
    folder, so two groups never write the same file and nothing is written above ``root``.
    """
    from orchestrator import CosimError, read_results, read_run_info

    root = Path(root)
    runs = sorted(p.parent for p in root.rglob("results.csv"))
    if not runs:
        raise CosimError("no results.csv under this folder", file=root)
    groups: dict[tuple[Path, int], dict[str, tuple[np.ndarray, str | None]]] = {}
    for run in runs:
        info = read_run_info(run)
        scene = int(info.get("parameters", {}).get("reference", {}).get("scene", 1))
        label, preset = _run_identity(run, info)
        group = groups.setdefault((run if run == root else run.parent, scene), {})
        if label in group:
            label = f"{label} ({run.name})"
        group[label] = (read_results(run), preset)
    paths = []
    for (folder, scene), group in groups.items():
        presets = {preset for _, preset in group.values()}
        common = len(presets) == 1 and None not in presets
        labelled = {(label if common or preset is None else f"{label}, {preset} gains"): results
                    for label, (results, preset) in group.items()}  # fmt: skip
        dest = Path(out) / folder.relative_to(root) if out is not None else folder
        paths += scene_figures(labelled, scene, dest, f"{next(iter(presets))} gains" if common else "")
    return paths
