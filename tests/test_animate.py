"""The animation: the body turns with (phi, theta, psi) as the model's rotation says, a frame changes with
the attitude alone, and the GIF has the frames asked for (command line and compare --animate)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from auv_cosim.animate import Animation, Track, body_outline, placed
from auv_cosim.cli import main

ROOT = Path(__file__).resolve().parent.parent


def bow_and_fin(eta):
    """Where the bow's tip and the fin's top end up (the last and the third-last lines of the outline)."""
    lines = placed(body_outline(1.0), eta)
    return lines[-1][:, -1], lines[-3][:, -1]


def test_the_body_turns_as_the_body_to_ned_rotation_says():
    bow, fin = bow_and_fin([0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(bow, [0.75, 0, 0], atol=1e-12)  # bow north, fin up (body -z = NED -z)
    assert fin[2] < 0 and abs(fin[1]) < 1e-12
    bow, _ = bow_and_fin([0, 0, 0, 0, 0, math.pi / 2])  # heading east
    np.testing.assert_allclose(bow, [0, 0.75, 0], atol=1e-12)
    bow, _ = bow_and_fin([0, 0, 0, 0, 0.3, 0])  # nose up: the bow rises (z decreases in NED)
    np.testing.assert_allclose(bow, [0.75 * math.cos(0.3), 0, -0.75 * math.sin(0.3)], atol=1e-12)
    _, fin = bow_and_fin([0, 0, 0, math.pi / 2, 0, 0])  # rolled to starboard: the fin leans east
    assert fin[1] > 0 and abs(fin[2]) < 1e-12
    bow, _ = bow_and_fin([5.0, -2.0, 3.0, 0, 0, 0])  # and the whole body moves with (x, y, z)
    np.testing.assert_allclose(bow, [5.75, -2.0, 3.0], atol=1e-12)


def track(attitude, n=11) -> Track:
    t = np.linspace(0, 1, n)
    eta = np.zeros((n, 6))
    eta[:, 0] = 10 * t  # moving north
    eta[:, 3:] = attitude
    return Track("test", t, eta, reference=eta[:, :3] + [0, 1, 0])


@pytest.mark.parametrize("axis", [3, 4, 5], ids=["phi", "theta", "psi"])
def test_a_frame_changes_with_the_attitude_alone(axis):
    level = Animation([track([0, 0, 0])], frames=11, panel_size=3, dpi=60)
    same = Animation([track([0, 0, 0])], frames=11, panel_size=3, dpi=60)
    attitude = [0.0, 0.0, 0.0]
    attitude[axis - 3] = 0.6
    turned = Animation([track(attitude)], frames=11, panel_size=3, dpi=60)
    try:
        a, b, c = level.image(5), same.image(5), turned.image(5)
        assert np.array_equal(a, b)  # drawing is deterministic: any difference below comes from the attitude
        assert np.count_nonzero(np.any(a != c, axis=-1)) > 10  # pixels of the body, drawn otherwise
        assert not np.array_equal(level.image(0), a)  # and the vehicle moves along the path
    finally:
        for movie in (level, same, turned):
            movie.close()


def test_animate_writes_a_gif_with_the_frames_asked_for(tmp_path, fmu_paths):
    run = tmp_path / "pid"
    assert main(["run", str(ROOT / "systems" / "pid.ssd"), "--stop-time", "0.5", "-o", str(run), "-q",
                 "--no-build"]) == 0  # fmt: skip
    assert main(["animate", str(run), "--frames", "4", "--no-mp4", "-q"]) == 0
    with Image.open(run / "animation.gif") as gif:
        assert gif.n_frames == 4
    # Never more frames than recorded points (51 here).
    assert main(["animate", str(run), "--frames", "500", "--no-mp4", "-q", "-o", str(tmp_path / "all.gif")]) == 0
    with Image.open(tmp_path / "all.gif") as gif:
        assert gif.n_frames == 51


def test_compare_animates_the_controllers_of_a_scene_side_by_side(tmp_path, fmu_paths):
    assert main(["compare", "--scenes", "1", "--stop-time", "0.3", "--no-plots", "--animate", "--frames", "3",
                 "--jobs", "2", "--no-build", "-q", "-o", str(tmp_path)]) == 0  # fmt: skip
    with Image.open(tmp_path / "paper" / "scene1" / "animation.gif") as gif:
        assert gif.n_frames == 3
        single_width = 5 * 80  # one panel's width in pixels
        assert gif.size[0] == 3 * single_width  # three panels: DLISMC, PID, DLPID
