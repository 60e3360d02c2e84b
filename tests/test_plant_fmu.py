"""AuvPlant.fmu standalone through fmpy: equilibria, damping law, energy, RK4 order, reaction torque, state."""

import math

import numpy as np
import pytest

from auv_core.params import vehicle_preset

STATES = ["x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
AXES = ["u", "v", "w", "p", "q", "r"]
P = vehicle_preset("standin")
AT_REST = {f"{n}0": 0.0 for n in STATES}


def run(fmu, parameters, h, n, inputs=None):
    plant = fmu("AuvPlant", "plant")
    plant.initialize(parameters)
    if inputs:
        plant.set(inputs)
    plant.step(h, n)
    return plant


def test_plant_at_rest_with_zero_input_stays_at_rest(fmu):
    # Weight = buoyancy, upright, no input, no disturbance: an equilibrium of Eq. 10, kept exactly.
    plant = run(fmu, {**AT_REST, "x0": 3.0, "z0": 7.0, "psi0": 0.4}, 0.01, 1000)
    np.testing.assert_array_equal(plant.get(STATES), [3.0, 0, 7.0, 0, 0, 0.4, 0, 0, 0, 0, 0, 0])


def test_pure_surge_force_reaches_the_terminal_speed_of_the_damping_law(fmu):
    tau = 100.0
    # (dt1 |u| + dt2) u = tau  =>  u = (-dt2 + sqrt(dt2^2 + 4 dt1 tau)) / (2 dt1)
    expected = (-P.dt2 + math.sqrt(P.dt2**2 + 4 * P.dt1 * tau)) / (2 * P.dt1)
    plant = run(fmu, {**AT_REST, "reaction_torque_mode": "off"}, 0.01, 6000, {"tau_u": tau})
    assert plant.get1("u") == pytest.approx(expected, rel=1e-9)
    # Surging accelerates pitch through M15 = m0 zG; the transient has decayed (to ~1e-10) by 60 s.
    assert plant.get(["v", "w", "p", "q", "r", "phi", "theta"]) == pytest.approx([0.0] * 7, abs=1e-8)
    assert plant.get1("x") == pytest.approx(expected * 60.0, rel=0.05)


def energy(s):
    """1/2 nu^T M nu + m0 g zG (1 - cos(theta) cos(phi)): written here from docs/MODEL.md section 2."""
    M = np.diag([P.m0, P.m0, P.m0, P.Ixx, P.Iyy, P.Izz])
    M[0, 4] = M[4, 0] = P.m0 * P.zG
    M[1, 3] = M[3, 1] = -P.m0 * P.zG
    nu = np.array(s[6:])
    return 0.5 * nu @ M @ nu + P.m0 * P.g * P.zG * (1 - math.cos(s[4]) * math.cos(s[3]))


CONSERVATIVE = {
    "dt1": 0.0, "dt2": 0.0, "d1": 0.0, "d2": 0.0, "reaction_torque_mode": "off",
    "x0": 0.0, "y0": 0.0, "z0": 0.0, "phi0": 0.3, "theta0": -0.2, "psi0": 0.1,
    "u0": 0.8, "v0": -0.3, "w0": 0.2, "p0": 0.4, "q0": -0.3, "r0": 0.25,
}  # fmt: skip


def test_energy_is_conserved_to_integration_accuracy_without_damping(fmu):
    drifts = []
    for substeps in (1, 2, 4):
        plant = fmu("AuvPlant", f"plant{substeps}")
        plant.initialize({**CONSERVATIVE, "substeps": substeps})
        e0 = energy(plant.get(STATES))
        worst = 0.0
        for _ in range(40):
            plant.step(0.05, 50)  # 100 s in all
            worst = max(worst, abs(energy(plant.get(STATES)) - e0) / e0)
        drifts.append(worst)
    assert drifts[0] < 1e-5
    # RK4's energy error falls with the step like its global error, ~ h^4 (ratio 16 per halving).
    assert drifts[0] / drifts[1] > 10 and drifts[1] / drifts[2] > 10


def test_rk4_is_fourth_order_in_the_internal_step(fmu):
    # Linear damping only: |u|u is not twice differentiable at u = 0, which would cap the observed order.
    params = {**CONSERVATIVE, "dt2": 70.0, "d2": 50.0, "reaction_torque_mode": "propeller"}
    inputs = {"tau_u": 80.0, "tau_v": -30.0, "tau_q": 5.0, "tau_r": 3.0, "tau_d_p": 2.0}

    def final_state(substeps):
        plant = fmu("AuvPlant", f"order{substeps}")
        plant.initialize({**params, "substeps": substeps})
        plant.set(inputs)
        plant.step(0.4, 25)  # 10 s
        return np.array(plant.get(STATES))

    reference = final_state(256)
    errors = [np.abs(final_state(s) - reference).max() for s in (1, 2, 4, 8)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), (errors, orders)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_roll_responds_to_surge_thrust_through_the_propeller_reaction_torque(fmu, sigma):
    tau = 120.0
    t_f = -sigma * (P.K_Q / P.K_T) * P.D_p * tau
    plant = run(fmu, {**AT_REST, "sigma": sigma}, 0.01, 1, {"tau_u": tau})
    assert plant.get1("reaction_torque") == pytest.approx(t_f, rel=1e-15)
    # From rest, roll accelerates in the direction of T_f and settles where the restoring moment
    # zG m0 g sin(phi) balances it.
    assert math.copysign(1.0, plant.get1("p")) == math.copysign(1.0, t_f)
    plant.step(0.01, 12000)
    assert math.sin(plant.get1("phi")) == pytest.approx(t_f / (P.zG * P.m0 * P.g), rel=1e-6)


def test_paper_mode_scales_the_roll_input_by_one_plus_kq_over_kt(fmu):
    k = P.K_Q / P.K_T
    plant = run(fmu, {**AT_REST, "reaction_torque_mode": "paper"}, 0.01, 1, {"tau_u": 120.0})
    assert plant.get1("reaction_torque") == 0.0  # surge thrust makes no torque in this mode
    plant.step(0.01, 500)
    assert plant.get1("phi") == 0.0
    plant.set({"tau_p": 10.0})
    plant.step(0.01, 1)
    assert plant.get1("reaction_torque") == pytest.approx(k * 10.0, rel=1e-15)
    plant.step(0.01, 12000)
    assert math.sin(plant.get1("phi")) == pytest.approx((1 + k) * 10.0 / (P.zG * P.m0 * P.g), rel=1e-6)


def test_off_mode_has_no_reaction_torque(fmu):
    plant = run(fmu, {**AT_REST, "reaction_torque_mode": "off"}, 0.01, 2000, {"tau_u": 120.0, "tau_p": 0.0})
    assert plant.get1("reaction_torque") == 0.0
    assert plant.get(["phi", "p"]) == [0.0, 0.0]


def test_thrust_is_clipped_to_the_thruster_limit_inside_the_plant(fmu):
    plant = run(fmu, AT_REST, 0.01, 1, {"tau_u": 500.0, "tau_v": -1e6, "tau_r": 150.0})
    assert plant.get(["tau_applied_u", "tau_applied_v", "tau_applied_r"]) == [200.0, -200.0, 150.0]
    plant.set({"tau_u": 0.0})
    plant.step(0.01, 1)
    assert plant.get1("tau_applied_u") == 0.0
    plant2 = run(fmu, {**AT_REST, "tau_max": 50.0}, 0.01, 1, {"tau_u": 120.0})
    assert plant2.get1("tau_applied_u") == 50.0


def test_outputs_do_not_feed_through_inputs_at_the_same_instant(fmu):
    # The declared ModelStructure says no output depends on an input; check it empirically.
    plant = run(fmu, {}, 0.01, 10)
    names = STATES + [f"tau_applied_{a}" for a in AXES] + ["reaction_torque"]
    before = plant.get(names)
    plant.set({f"tau_{a}": 50.0 for a in AXES} | {f"tau_d_{a}": 5.0 for a in AXES})
    assert plant.get(names) == before
    plant.step(0.01)
    assert plant.get(names) != before


def test_get_and_set_fmu_state_restores_a_run_bit_for_bit(fmu):
    plant = run(fmu, {"substeps": 2}, 0.01, 0)
    h = 0.01

    def drive(k0, k1):
        out = []
        for k in range(k0, k1):
            plant.set({"tau_u": 150 * math.sin(0.1 * k), "tau_v": 90 * math.cos(0.07 * k), "tau_p": 3.0,
                       "tau_d_q": math.sin(0.3 * k * h)})  # fmt: skip
            plant.slave.doStep(k * h, h)
            out.append(plant.get(STATES + ["reaction_torque", "tau_applied_u"]))
        return out

    drive(0, 300)
    state = plant.slave.getFMUstate()
    first = drive(300, 600)
    plant.slave.setFMUstate(state)
    assert drive(300, 600) == first
    # Serialized and deserialized (e.g. written to disk by a master) it restores just as exactly.
    blob = plant.slave.serializeFMUstate(state)
    plant.slave.freeFMUstate(state)
    restored = plant.slave.deSerializeFMUstate(blob)
    plant.slave.setFMUstate(restored)
    assert drive(300, 600) == first
    plant.slave.freeFMUstate(restored)
