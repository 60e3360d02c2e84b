"""The co-simulation against the independent monolithic reference of verification/ (issue 5).

The co-simulation runs as a user runs it: the orchestrator on systems/<controller>.ssd with the scene's and
the preset's parameter sets. The reference is the same closed loop in one plain loop, integrated between
samples by solve_ivp (DOP853, rtol 1e-10) instead of RK4. 100 s at h = 10 ms, both scenes, each controller
and preset.

The heavy runs (about 25 co-simulations and 25 references) are computed once per module, in one worker
process per core, and only for the tests that were selected (``-k`` works without paying for the rest).
Nothing is cached between sessions.
"""

from __future__ import annotations

import math
import sys

import pytest

from auv_cosim.scenarios import Scenario
from auv_cosim.verification.agreement import (
    ORDER_NOMINAL,
    ORDER_SMOOTH,
    ORDER_SUBSTEPS,
    RELAY_HORIZON,
    TOLERANCE,
    agreement,
    relay_cases,
    relay_study,
    rk4_order,
    run_parallel,
    smooth_cases,
)
from auv_cosim.verification.monolithic import closed_loop, reference_run
from orchestrator.errors import ParameterError

SMOOTH = smooth_cases()
RELAY = relay_cases()
ALL = SMOOTH + RELAY
SUBSTEPS = ORDER_SUBSTEPS


def _ids(case: Scenario) -> str:
    return case.name


def uses(keys):
    """Declare the module-level work a test needs: ``keys(params) -> [(kind, case), ...]``."""

    def mark(test):
        test.work_keys = keys
        return test

    return mark


def _task(key):
    kind, case = key
    if kind == "agreement":
        return agreement, (case,)
    if kind == "relay":
        return relay_study, (case,)
    if kind == "order":
        return rk4_order, (case, SUBSTEPS)
    raise KeyError(kind)


@pytest.fixture(scope="module")
def computed(request, fmu_paths):
    """Every selected test's runs, computed once in parallel worker processes (longest first)."""
    module = sys.modules[__name__]
    wanted = set()
    for item in request.session.items:
        if getattr(item, "module", None) is module and hasattr(item.function, "work_keys"):
            params = item.callspec.params if hasattr(item, "callspec") else {}
            wanted.update(item.function.work_keys(params))
    order = {"relay": 0, "order": 1, "agreement": 2}
    keys = sorted(wanted, key=lambda k: (order[k[0]], k[1].name))
    return dict(zip(keys, run_parallel([_task(k) for k in keys]), strict=True))


def _agreement_of(computed, case):
    return computed[("relay", case)].agreement if ("relay", case) in computed else computed[("agreement", case)]


def _agreement_key(case):
    return [("relay" if case in RELAY else "agreement", case)]


# ------------------------------------------------------------------------------------- agreement
@pytest.mark.parametrize("case", SMOOTH, ids=_ids)
@uses(lambda p: _agreement_key(p["case"]))
def test_cosimulation_agrees_with_the_monolithic_reference_to_1e_6_over_100_s(computed, case):
    a = _agreement_of(computed, case)
    assert a.stop_time == 100.0 and a.step_size == 0.01
    assert a.configuration_problems == []
    assert a.max_position <= TOLERANCE, f"{case.name}: position differs by {a.max_position:.3e} m"
    assert a.max_attitude <= TOLERANCE, f"{case.name}: attitude differs by {a.max_attitude:.3e} rad"
    # Independent integrators never agree bit for bit: zero would mean a run was compared with itself.
    assert a.max_position > 0.0 and a.max_attitude > 0.0


@pytest.mark.parametrize("case", ALL, ids=_ids)
@uses(lambda p: _agreement_key(p["case"]))
def test_the_controller_fmu_gives_exactly_the_core_output_for_the_inputs_the_master_delivered(computed, case):
    # The core replayed on the recorded plant state and reference of each t_n: no delay, no lost input,
    # the FMU's committed state is the core's, over all 10 000 samples.
    a = _agreement_of(computed, case)
    assert a.replay_max_thrust_difference == 0.0
    assert a.configuration_problems == []


# --------------------------------------------------------------------------------- relay presets
@pytest.mark.parametrize("case", RELAY, ids=_ids)
@uses(lambda p: [("relay", p["case"])])
def test_relay_like_presets_agree_to_1e_6_until_the_relay_amplifies_the_integration_error(computed, case):
    study = computed[("relay", case)]
    a = study.agreement
    assert a.configuration_problems == []
    assert a.first_above_tolerance is not None  # it does not hold over the whole run (see the next test)
    assert a.first_above_tolerance >= RELAY_HORIZON[case.controller, case.preset]
    # The parting is seeded by integration error, not by a difference in the system: with 4 RK4 substeps
    # (256 times smaller local error) the co-simulation stays within 1e-6 of the reference for longer.
    refined = study.horizon[4]
    assert refined is None or refined > study.horizon[1]
    # Over the whole run the statistics of the two trajectories agree.
    cm, rm = a.cosim_metrics, a.reference_metrics
    assert cm["position.iae"] == pytest.approx(rm["position.iae"], rel=0.01)
    assert cm["position.final_rms"] == pytest.approx(rm["position.final_rms"], rel=0.25)
    for axis in "uvw":
        key = f"tau_{axis}.saturated_fraction"
        assert cm[key] == pytest.approx(rm[key], abs=0.01)


@pytest.mark.parametrize("case", RELAY, ids=_ids)
@uses(lambda p: [("relay", p["case"])])
def test_relay_like_presets_part_even_between_two_accurate_references(computed, case):
    # The reference at rtol 1e-10 and the tight one (rtol 1e-12, atol 1e-14, 4 steps per interval): both
    # accurate, yet the closed loop amplifies their differences to far beyond 1e-6 within 100 s. 1e-6 over
    # 100 s is not a property any solver can have here, so it is not asked of the co-simulation.
    study = computed[("relay", case)]
    assert study.tolerance_first_above is not None and study.tolerance_first_above < 100.0
    assert study.tolerance_drift > 100 * TOLERANCE


@pytest.mark.parametrize("case", RELAY, ids=_ids)
@uses(lambda p: [("relay", p["case"])])
def test_every_step_of_a_relay_like_run_is_the_exact_flow_under_the_held_input(computed, case):
    # What holds over all 100 s: each recorded step x_n -> x_n+1 of the co-simulation is the exact solution
    # from x_n under the thrust the controller gave (clipped, with its reaction torque) and the disturbance
    # at t_n, to within RK4's local error; and the plant applied exactly that thrust.
    local = computed[("relay", case)].local
    assert local.applied == 0.0
    assert local.position <= TOLERANCE / 10 and local.attitude <= TOLERANCE / 10


# --------------------------------------------------------------------------------------- RK4 order
@uses(lambda p: [("order", ORDER_SMOOTH)])
def test_halving_the_plant_step_shrinks_the_error_16_fold_when_the_right_hand_side_is_smooth(computed):
    order = computed[("order", ORDER_SMOOTH)]
    assert order.substeps == list(SUBSTEPS)
    # Integration-dominated at every step count: the smallest error is far above the reference's own.
    assert order.errors[-1] > 100 * order.reference_error
    assert order.errors[0] > 1e-8  # far above rounding too
    # RK4: global error ~ (h/substeps)^4, 16 times smaller per halving. 1, 2 or 8 (no effect, first or third
    # order, a broken stage) fall outside.
    for ratio in order.ratios + order.successive_ratios:
        assert 14.0 <= ratio <= 18.5, f"halving ratios {order.ratios}, successive {order.successive_ratios}"


@uses(lambda p: [("order", ORDER_NOMINAL)])
def test_with_the_nominal_quadratic_damping_halving_the_plant_step_still_converges(computed):
    # |u|u has a jumping second derivative at u = 0: RK4 drops to local order 3 at those steps and the
    # global ratio per halving varies (documented in docs/REPRODUCTION.md); the error still falls fast.
    order = computed[("order", ORDER_NOMINAL)]
    assert order.errors[-1] > 10 * order.reference_error
    assert all(r > 2.0 for r in order.ratios)
    assert order.errors[0] / order.errors[-1] >= 16.0
    assert order.errors[0] <= TOLERANCE


@uses(lambda p: [("order", ORDER_SMOOTH)])
def test_the_reference_is_a_thousand_times_more_accurate_than_the_tolerance(computed):
    # rtol 1e-10 against the tight reference (rtol 1e-12, 4 steps per interval) over 100 s.
    assert computed[("order", ORDER_SMOOTH)].reference_error < TOLERANCE / 1000


# ------------------------------------------------------------------------------ the reference itself
def test_the_reference_holds_the_disturbance_and_samples_the_controller_at_t_n():
    run = reference_run("dlismc", "tuned", 1, stop_time=0.5)
    loop = closed_loop("dlismc", "tuned", 1)
    controller = loop.make_controller()
    state = [run[f"plant.{n}"][0] for n in ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")]
    eta_d, eta_d_dot, eta_d_ddot = loop.trajectory(0.0)
    tau = controller.output(0.0, state, eta_d + eta_d_dot + eta_d_ddot)
    assert [run[f"controller.tau_{a}"][0] for a in "uvwpqr"] == list(tau)
    assert [run[f"disturbance.tau_d_{a}"][3] for a in "uvwpqr"] == list(loop.disturbance(0.03))
    # What the plant applied over [t_n, t_n+1) is the clipped command of t_n (recorded at t_n+1).
    for n in range(len(run) - 1):
        for a in "uvwpqr":
            assert run[f"plant.tau_applied_{a}"][n + 1] == max(-200.0, min(200.0, run[f"controller.tau_{a}"][n]))
    assert math.isclose(run["time"][-1], 0.5)


def test_the_reference_refuses_a_parameter_that_does_not_exist():
    with pytest.raises(ParameterError, match="plant.m00"):
        closed_loop("pid", "paper", 1, {"plant.m00": 1.0})
    with pytest.raises(ParameterError, match="controller.alpha1_x"):
        closed_loop("pid", "paper", 1, {"controller.alpha1_x": 1.0})


def test_a_strict_scenario_refuses_a_preset_the_controller_lacks_with_our_error():
    """Strict, a preset the controller has no parameter set for is a ParameterError naming the controller
    and the preset (the command line shows it in one line), never a silent run of the paper gains."""
    scenario = Scenario(1, "pid", "no_such_preset")
    with pytest.raises(ParameterError, match="pid has no 'no_such_preset' parameter set"):
        scenario.parameter_sets()
    assert scenario.parameter_sets(strict=False)[-1].name.endswith("paper.ssv")
