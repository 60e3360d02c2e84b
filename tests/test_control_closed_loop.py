"""Closed loops of the plant core and each controller core on the paper's Scene 2, stepped by a plain loop.

No orchestrator and no FMU: the sampled-data semantics of docs/CONTROLLERS.md written out in a few lines
(sample at t_n = n h, thrust and disturbance held over the step).
"""

import math

import pytest

from auv_core.control import controller_preset, make_controller
from auv_core.disturbance import Disturbance, disturbance_preset
from auv_core.params import initial_state, vehicle_preset
from auv_core.plant import Plant
from auv_core.reference import scene

H = 0.01


def closed_loop(kind, preset, scene_number=2, stop=100.0):
    """Position error |(x, y, z) - (x_d, y_d, z_d)| and thrust at every sample t_n = n h."""
    controller = make_controller(kind, controller_preset(kind, preset))
    plant = Plant(vehicle_preset("standin"), initial_state())
    disturbance, reference = Disturbance(disturbance_preset("paper")), scene(scene_number)
    errors, thrust = [], []
    for n in range(round(stop / H)):
        t = n * H
        eta_d, eta_d_dot, eta_d_ddot = reference(t)
        tau = controller.output(t, plant.state, eta_d + eta_d_dot + eta_d_ddot)
        controller.commit(H)
        errors.append(math.dist(plant.state[:3], eta_d[:3]))
        thrust.append(tau)
        plant.step(t, H, tau, disturbance(t))
    return errors, thrust


def test_tuned_dlismc_brings_scene_2_position_error_below_half_a_metre_within_30_s():
    errors, thrust = closed_loop("dlismc", "tuned")
    assert errors[0] > 10.0  # it starts far away (eta(0) of the paper)
    assert max(errors[round(30 / H) :]) < 0.5
    # docs/MODEL.md 7.1: steady thrust below the limit (the transient saturates).
    assert max(abs(t) for tau in thrust[round(30 / H) :] for t in tau) < 200.0


@pytest.mark.parametrize("kind,preset", [("dlismc", "paper"), ("pid", "paper")])
def test_paper_dlismc_and_pid_also_track_scene_2_within_30_s(kind, preset):
    errors, _ = closed_loop(kind, preset)
    assert max(errors[round(30 / H) :]) < 0.5


def test_tuned_dlpid_tracks_scene_2_by_the_end_of_the_run():
    # Slower than the others (docs/MODEL.md 7.3 expects about 0.23 m final-20 s RMS): below 0.5 m over the last 20 s.
    errors, _ = closed_loop("dlpid", "tuned")
    assert max(errors[-round(20 / H) :]) < 0.5


def test_paper_dlismc_relays_its_linear_thrust_as_model_md_warns():
    # alpha2/alpha1 = 1e10 in x and y: tau_u, tau_v, tau_w sit at +-200 N in (nearly) every sample.
    _, thrust = closed_loop("dlismc", "paper", stop=30.0)
    steady = thrust[round(15 / H) :]
    for j in range(3):
        assert sum(abs(tau[j]) == 200.0 for tau in steady) / len(steady) > 0.95


def _table() -> None:
    """Print the final-20 s RMS position error and saturation figures of every preset on both scenes."""
    print(
        "controller preset scene  rms_final20_m  max_final20_m  t(<0.5 m)_s  saturated_samples  per_axis(u v w p q r)"
    )
    for kind, preset in [("dlismc", "paper"), ("dlismc", "tuned"), ("pid", "paper"), ("dlpid", "paper"),
                         ("dlpid", "tuned")]:  # fmt: skip
        for number in (1, 2):
            errors, thrust = closed_loop(kind, preset, number)
            last = errors[-round(20 / H) :]
            rms = math.sqrt(sum(e * e for e in last) / len(last))
            settle = next((i * H for i in range(len(errors)) if max(errors[i:]) < 0.5), float("nan"))
            saturated = [[abs(t) >= 200.0 for t in tau] for tau in thrust]
            any_axis = sum(any(s) for s in saturated) / len(saturated)
            per_axis = " ".join(f"{sum(s[j] for s in saturated) / len(saturated):.2f}" for j in range(6))
            print(f"{kind:10s} {preset:6s} {number:5d}  {rms:13.4f}  {max(last):13.4f}  {settle:11.2f}  "
                  f"{any_axis:17.3f}  {per_axis}")  # fmt: skip


if __name__ == "__main__":
    _table()
