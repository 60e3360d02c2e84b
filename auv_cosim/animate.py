"""Animations of saved runs (``auv-cosim animate``, ``compare --animate``): the vehicle drawn as a body whose
attitude follows (phi, theta, psi), moving along the reference path, with the simulation time shown.

The body is a hull (an ellipsoid's outline), a dorsal fin pointing to body -z and a pair of hydroplanes
along body y, rotated by the body-to-inertial R(phi, theta, psi) of :func:`auv_core.kinematics.rotation_matrix`
(the one rotation of the model) and placed at (x, y, z), in the NED frame: north, east, and depth drawn
downwards. It is drawn larger than life (a fixed fraction of the path's extent; the title says by how much),
so that its attitude stays visible on a path of tens of metres. Several runs are drawn side by side on the
same axes limits and the same clock. A GIF is written with matplotlib's Pillow writer (Pillow comes with
matplotlib); an MP4 too where ffmpeg is installed.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from auv_core.kinematics import rotation_matrix  # noqa: E402
from auv_core.names import COORDINATES  # noqa: E402

VEHICLE_FRACTION = 0.2
"""The drawn hull's length as a fraction of the largest extent of the path."""
HULL_LENGTH_TO_DIAMETER = 6.0


@dataclass
class Track:
    """What an animation draws of one run: ``time`` (n,), ``eta`` (n, 6) = x, y, z, phi, theta, psi, and
    the reference position (n, 3), or None when the run did not record it."""

    label: str
    time: np.ndarray
    eta: np.ndarray
    reference: np.ndarray | None = None


def _columns(names: Sequence[str], wanted: Sequence[str]) -> list[str] | None:
    """The columns ``<component>.<w>`` for every ``w`` in ``wanted``, all of one component, or None."""
    for component in dict.fromkeys(n.rsplit(".", 1)[0] for n in names if "." in n):
        columns = [f"{component}.{w}" for w in wanted]
        if all(c in names for c in columns):
            return columns
    return None


def read_track(run_dir: str | Path, label: str | None = None) -> Track:
    """The track of a saved run: the first component that recorded x ... psi (the plant) and the one that
    recorded x_d, y_d, z_d (the reference), if any."""
    from orchestrator import CosimError, read_results

    from .scenarios import CONTROLLERS

    run_dir = Path(run_dir)
    results = read_results(run_dir)
    names = results.dtype.names
    pose = _columns(names, COORDINATES)
    if pose is None:
        raise CosimError(f"the results record no component with all of {', '.join(COORDINATES)}: nothing to "
                         "animate (record them, e.g. --record 'plant.*')", file=run_dir / "results.csv")  # fmt: skip
    if len(results) < 2:
        raise CosimError("the results hold fewer than two points: nothing to animate", file=run_dir / "results.csv")
    reference = _columns(names, [f"{c}_d" for c in COORDINATES[:3]])
    return Track(
        label or CONTROLLERS.get(run_dir.name, run_dir.name),
        np.asarray(results["time"], dtype=float),
        np.column_stack([results[c] for c in pose]).astype(float),
        np.column_stack([results[c] for c in reference]).astype(float) if reference else None,
    )


def body_outline(length: float) -> list[np.ndarray]:
    """The vehicle's outline in the body frame (x forward, y starboard, z down): each item a (3, k) line."""
    radius = length / (2 * HULL_LENGTH_TO_DIAMETER)
    s = np.linspace(0, 2 * np.pi, 25)
    x = np.linspace(-length / 2, length / 2, 13)
    r = radius * np.sqrt(np.clip(1 - (2 * x / length) ** 2, 0, None))
    lines = []
    for c, sn in ((1, 0), (0, 1), (-1, 0), (0, -1)):  # four meridians of the hull
        lines.append(np.vstack([x, c * r, sn * r]))
    for k in (3, 6, 9):  # three rings
        lines.append(np.vstack([np.full_like(s, x[k]), r[k] * np.cos(s), r[k] * np.sin(s)]))
    tail = -0.4 * length
    lines.append(np.array([[tail, tail - 0.1 * length, -0.5 * length], [0, 0, 0], [0, -3 * radius, -3 * radius]]))
    lines.append(np.array([[tail, tail], [-3 * radius, 3 * radius], [0, 0]]))  # hydroplanes
    lines.append(np.array([[length / 2, 0.75 * length], [0, 0], [0, 0]]))  # the bow's direction
    return lines


def placed(outline: Sequence[np.ndarray], eta: Sequence[float]) -> list[np.ndarray]:
    """The outline rotated by R(phi, theta, psi) and moved to (x, y, z): NED coordinates of each line."""
    R = np.array(rotation_matrix(eta[3], eta[4], eta[5])).reshape(3, 3)
    position = np.asarray(eta[:3], dtype=float).reshape(3, 1)
    return [R @ line + position for line in outline]


class Animation:
    """The figure and its artists for a set of tracks, one 3-D panel each, on one clock."""

    def __init__(self, tracks: Sequence[Track], frames: int = 120, panel_size: float = 5.0, dpi: int = 80) -> None:
        if not tracks:
            raise ValueError("no track to animate")
        self.tracks = list(tracks)
        first = self.tracks[0]
        n = len(first.time)
        self.indices = np.unique(np.linspace(0, n - 1, max(1, min(frames, n))).round().astype(int))
        self.times = first.time[self.indices]
        points = [t.eta[:, :3] for t in self.tracks] + [t.reference for t in self.tracks if t.reference is not None]
        cloud = np.vstack(points)
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        extent = float(max(np.max(high - low), 1.0))
        self.length = VEHICLE_FRACTION * extent
        self.outline = body_outline(self.length)
        centre, half = (low + high) / 2, extent / 2 + self.length
        self.fig = plt.figure(figsize=(panel_size * len(self.tracks), panel_size + 0.4), dpi=dpi)
        self.panels = []
        for k, track in enumerate(self.tracks):
            ax = self.fig.add_subplot(1, len(self.tracks), k + 1, projection="3d")
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
            ax.set_zlim(centre[2] + half, centre[2] - half)  # depth grows downwards
            ax.set_xlabel("x north [m]")
            ax.set_ylabel("y east [m]")
            ax.set_zlabel("z down [m]")
            ax.set_title(track.label)
            if track.reference is not None:
                ref = track.reference
                ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "--", color="0.6", lw=1.0, label="reference")
            (trail,) = ax.plot([], [], [], color="tab:blue", lw=1.2, label="path")
            colours = ["k"] * (len(self.outline) - 3) + ["tab:red", "tab:orange", "tab:green"]  # fin, planes, bow
            body = [ax.plot([], [], [], color=c, lw=1.6)[0] for c in colours]
            (target,) = ax.plot([], [], [], "o", color="tab:red", ms=4, label="reference point")
            self.panels.append((track, trail, body, target))
        self.clock = self.fig.suptitle("", fontsize=12)
        self.fig.text(0.01, 0.01, f"vehicle drawn {self.length:.3g} m long (not to scale); red: dorsal fin (body -z)",
                      fontsize=7, color="0.3")  # fmt: skip

    def _index(self, track: Track, t: float) -> int:
        return min(int(np.searchsorted(track.time, t, side="right")) - 1, len(track.time) - 1)

    def draw(self, frame: int) -> list:
        """Bring every panel to frame ``frame``; returns the artists."""
        t = float(self.times[frame])
        artists = [self.clock]
        for track, trail, body, target in self.panels:
            k = max(self._index(track, t), 0)
            eta = track.eta[k]
            trail.set_data_3d(track.eta[: k + 1, 0], track.eta[: k + 1, 1], track.eta[: k + 1, 2])
            for line, xyz in zip(body, placed(self.outline, eta), strict=True):
                line.set_data_3d(xyz[0], xyz[1], xyz[2])
            if track.reference is not None:
                target.set_data_3d([track.reference[k, 0]], [track.reference[k, 1]], [track.reference[k, 2]])
            artists += [trail, *body, target]
        self.clock.set_text(f"t = {t:6.2f} s")
        return artists

    def image(self, frame: int) -> np.ndarray:
        """Frame ``frame`` rendered, as an (h, w, 4) array of RGBA bytes."""
        self.draw(frame)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba()).copy()

    def save(self, out: Path, fps: float = 10.0, mp4: bool = True, progress: bool = True) -> list[Path]:
        """``out``.gif, and ``out``.mp4 where ffmpeg is available; the paths written. ``progress``: show the
        frames drawn on stderr (:class:`~orchestrator.observers.ProgressBar`)."""
        out.parent.mkdir(parents=True, exist_ok=True)
        writers = [(out.with_suffix(".gif"), animation.PillowWriter(fps=fps))]
        if mp4 and animation.writers.is_available("ffmpeg"):
            writers.append((out.with_suffix(".mp4"), animation.FFMpegWriter(fps=fps)))
        from orchestrator.observers import ProgressBar

        # Drawing the frames takes seconds (10-20 s for 120): a bar on a terminal, a line every 5 s in a log.
        total = len(self.times) * len(writers)
        bar = ProgressBar(total, label=f"animation {out.name}", quiet=not progress)
        bar.start([], {})
        done = 0
        for path, writer in writers:
            # Into a private name with the same suffix (the writers choose the format by it), renamed over
            # the path at the end: a link planted at the path is replaced, never written through.
            tmp = path.with_name(f".{secrets.token_hex(6)}.{path.name}")
            try:
                # The writer's own loop (FuncAnimation would draw every frame twice: to show, to grab).
                with writer.saving(self.fig, str(tmp), self.fig.dpi):
                    for frame in range(len(self.times)):
                        self.draw(frame)
                        writer.grab_frame()
                        done += 1
                        bar.sample(done, 0.0, ())
                os.replace(tmp, path)
            finally:
                tmp.unlink(missing_ok=True)
        bar.finish({"steps": total})
        return [path for path, _ in writers]

    def close(self) -> None:
        plt.close(self.fig)


def _check_writable(folder: Path) -> None:
    """Raise the file system's own error (PermissionError, read-only, ...) if ``folder`` takes no new file,
    by making and removing one there."""
    import tempfile

    folder.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".animation-", suffix=".tmp"):
            pass
    except OSError as exc:  # said of the folder, not of the probe file's random name
        raise type(exc)(exc.errno, exc.strerror, str(folder)) from None


def animate_runs(runs: Sequence[str | Path], out: str | Path, fps: float = 10.0, frames: int = 120,
                 mp4: bool = True, progress: bool = True) -> list[Path]:  # fmt: skip
    """Animate saved runs side by side into ``out``.gif (and ``out``.mp4 where ffmpeg exists); a ``.gif``
    or ``.mp4`` suffix of ``out`` is dropped first; ``progress``: the frames drawn, on stderr. Returns the
    paths written."""
    out = Path(out)
    if out.suffix.lower() in (".gif", ".mp4"):
        out = out.with_suffix("")
    _check_writable(out.parent)  # before any frame is drawn: a folder refused at the end wastes the minutes
    movie = Animation([read_track(r) for r in runs], frames=frames)
    try:
        return movie.save(out, fps=fps, mp4=mp4, progress=progress)
    finally:
        movie.close()
