"""The algorithms over pure-Python slaves (orchestrator.fake_slave, as libcosim tests over mock_slave): Gauss-Seidel,
Jacobi, multirate, the rollback of a discarded step and an FMU that asks to stop, with no FMU built."""

from __future__ import annotations

import pytest

from orchestrator.algorithms import ALGORITHMS, FixedStep, StepRefused, make_algorithm, register
from orchestrator.errors import FmuCallError
from orchestrator.exchange import ExchangePlan
from orchestrator.fake_slave import FakeSlave, wiring
from orchestrator.retry import RetryOnDiscard
from orchestrator.slave import Slave

K, H = -0.5, 0.1


def integrator(x0=1.0, **kw) -> FakeSlave:
    """x' = u, integrated exactly under a held input: x += h u."""

    def compute(s, t, h):
        s.values["x"] += h * s.values["u"]

    return FakeSlave("integrator", {"x": ("Real", "output", x0), "u": ("Real", "input", 0.0)}, compute, **kw)


def gain(k=K, name="gain") -> FakeSlave:
    """y = k u at once (direct feedthrough)."""
    return FakeSlave(name, {"u": ("Real", "input", 0.0), "y": ("Real", "output", 0.0)},
                     outputs=lambda s: s.values.update(y=k * s.values["u"]), feedthrough={"y": {"u"}})  # fmt: skip


LOOP = [("integrator", "x", "gain", "u"), ("gain", "y", "integrator", "u")]


def run(algorithm, slaves, connections=LOOP, record=(("integrator", "x"),), n=10, retry=None):
    """Step as the execution does: setup, initialize, start, then do_step to t0 + n h; the recorded rows, and
    the refusal that ended it (or None)."""
    instances = {s.name: s for s in slaves}
    algorithm.setup(wiring(slaves, connections), instances, list(record))
    algorithm.initialize(0.0)
    algorithm.start(0.0)
    rows = [list(algorithm.row)]
    step = RetryOnDiscard(algorithm, slaves, *retry) if retry else algorithm
    for k in range(n):
        taken = step.do_step(k * H, H, (k + 1) * H)
        if isinstance(taken, StepRefused):
            return rows, taken
        assert taken == H  # the step it took: the whole one
        rows.append(list(algorithm.row))
    return rows, None


def test_the_fake_slave_and_the_fmu_instances_implement_the_slave_protocol():
    from orchestrator.fmu import Fmi3Instance, FmuInstance

    assert isinstance(gain(), Slave)
    for cls in (FmuInstance, Fmi3Instance):  # every method of the protocol is there
        methods = ("step_call", "get_call", "set_call", "buffer", "kind_of", "get_state", "rollback_refusal",
                   "terminated", "last_successful_time", "fail")  # fmt: skip
        assert all(hasattr(cls, m) for m in methods)


def test_gauss_seidel_passes_a_feedthrough_block_without_delay():
    rows, _ = run(make_algorithm("gauss-seidel"), [integrator(), gain()])
    x = [1.0]
    for _ in range(10):
        x.append(x[-1] + H * (K * x[-1]))
    assert [r[0] for r in rows] == x


def test_gauss_seidel_sets_a_feedthrough_input_before_reading_the_output_that_depends_on_it():
    g = gain()
    run(make_algorithm("gauss-seidel"), [integrator(), g], n=1)
    assert g.calls[:2] == ["set u", "get y"]


def test_jacobi_adds_one_step_of_delay_per_feedthrough_block():
    rows, _ = run(make_algorithm("jacobi"), [integrator(), gain()])
    x_prev, x = 1.0, [1.0]
    for _ in range(10):
        x_prev, x_next = x[-1], x[-1] + H * (K * x_prev)  # u_n = k x_(n-1)
        x.append(x_next)
    assert [r[0] for r in rows] == x


def test_multirate_holds_a_slow_components_output_over_its_step_and_steps_it_by_its_own_step():
    g = gain()
    rows, _ = run(make_algorithm("gauss-seidel", decimation={"gain": 2}, step_size=H), [integrator(), g])
    x = [1.0]
    for n in range(10):
        x.append(x[-1] + H * (K * x[2 * (n // 2)]))  # u_n = k x at the gain's last point, held
    assert [r[0] for r in rows] == pytest.approx(x, rel=0, abs=1e-15)
    assert [t for t, _ in g.steps] == pytest.approx([2 * k * H for k in range(5)])  # at 0, 0.2, ... 0.8
    assert [h for _, h in g.steps] == [2 * H] * 5  # by its own step


def test_a_discarded_step_is_retried_from_a_checkpoint_in_sub_steps_and_the_run_goes_on_as_exactly():
    def refuses(t, h):  # the step from 0.3 s refuses anything longer than 0.05 s
        return 0.3 - 1e-9 <= t < 0.4 - 1e-9 and h > 0.05 + 1e-9

    slaves = [integrator(discard_when=refuses), gain()]
    step = RetryOnDiscard.possible(slaves)
    assert step is None
    algorithm = make_algorithm("gauss-seidel")
    rows, refused = run(algorithm, slaves, retry=(100, 4))
    assert refused is None
    x = [1.0]
    for n in range(10):
        if n == 3:  # two sub-steps of 0.05 s, values exchanged between them
            mid = x[-1] + 0.05 * K * x[-1]
            x.append(mid + 0.05 * K * mid)
        else:
            x.append(x[-1] + H * (K * x[-1]))
    assert [r[0] for r in rows] == pytest.approx(x, rel=1e-15)
    # The replay from the checkpoint at t0 went through 0, 0.1, 0.2 again, exactly as the first time.
    assert [t for t, _ in slaves[0].steps[:8]] == pytest.approx([0, 0.1, 0.2, 0.3, 0, 0.1, 0.2, 0.3])


def test_a_discard_is_not_retried_when_a_slave_cannot_roll_back():
    slaves = [integrator(discard_when=lambda t, h: t > 0.25, can_roll_back=False), gain()]
    assert RetryOnDiscard.possible(slaves) == "integrator cannot get and set its state"
    rows, refused = run(make_algorithm("jacobi"), slaves)
    assert refused is not None and not refused.terminated and refused.time == pytest.approx(0.3)
    assert len(rows) == 4


def test_a_discard_of_a_slow_component_is_not_retried_in_smaller_steps():
    slaves = [integrator(), gain()]
    slow = FakeSlave("slow", {"v": ("Real", "output", 0.0)}, discard_when=lambda t, h: t > 0.3)
    algorithm = make_algorithm("gauss-seidel", decimation={"slow": 2}, step_size=H)
    with pytest.raises(FmuCallError, match="a component that steps every 2 base steps is not retried"):
        run(algorithm, [*slaves, slow], retry=(100, 4))


def test_a_slave_that_asks_to_stop_at_the_steps_end_gets_a_last_row_there_and_the_others_finish_the_step():
    stopper = integrator(discard_when=lambda t, h: t > 0.45, terminate=True)
    g = gain()
    rows, refused = run(make_algorithm("gauss-seidel"), [stopper, g])
    assert refused.terminated and refused.completed and refused.last_successful_time == pytest.approx(0.6)
    assert refused.instance is stopper and len(rows) == 6


def test_a_slave_that_stops_inside_the_step_ends_the_run_at_the_last_point_every_slave_reached():
    stopper = integrator(discard_when=lambda t, h: t > 0.45, terminate=True, stop_at=lambda t, h: t + h / 2)
    _, refused = run(make_algorithm("jacobi"), [stopper, gain()])
    assert refused.terminated and not refused.completed
    assert refused.last_successful_time == pytest.approx(0.55)


def test_an_error_status_of_a_step_is_raised_naming_the_slave_and_the_time():
    broken = integrator()
    broken.do_step = lambda t, h: 3  # Error
    with pytest.raises(FmuCallError, match="fakeDoStep returned Error") as caught:
        run(make_algorithm("gauss-seidel"), [broken, gain()])
    assert caught.value.component == "integrator" and caught.value.time == 0.0


def test_the_registry_declares_each_algorithms_options_and_refuses_one_it_does_not_take():
    assert set(ALGORITHMS) >= {"gauss-seidel", "jacobi"}
    assert ALGORITHMS["jacobi"].options == ("decimation", "step_size", "watchdog")
    with pytest.raises(ValueError, match="takes no option tolerance"):
        make_algorithm("jacobi", tolerance=1e-6)


def test_a_third_algorithm_is_one_registration():
    class Reversed(FixedStep):
        """Jacobi in reverse component order: same values as Jacobi, other call order."""

        name = "reversed-jacobi"

        def exchange_plan(self, wiring, instances, record, file):
            return ExchangePlan(wiring, instances, wiring.components[::-1], set(), record, self.watchdog)

    register("reversed-jacobi", Reversed, summary="for this test")
    try:
        rows, _ = run(make_algorithm("reversed-jacobi"), [integrator(), gain()])
        jacobi, _ = run(make_algorithm("jacobi"), [integrator(), gain()])
        assert rows == jacobi
    finally:
        del ALGORITHMS["reversed-jacobi"]


def test_row_fetches_give_each_observer_its_own_columns_from_one_exchange():
    # Observers pull: the plan reads the union of what they record; each set of columns is one row fetch,
    # filled from the exchange's buffers, and holds exactly its own values.
    slaves = [integrator(), gain()]
    algorithm = make_algorithm("gauss-seidel")
    union = [("integrator", "x"), ("gain", "y")]
    algorithm.setup(wiring(slaves, LOOP), {s.name: s for s in slaves}, union)
    only_y = algorithm.row_fetch([("gain", "y")])
    both = algorithm.row_fetch([("gain", "y"), ("integrator", "x")])  # another order than the plan reads them
    algorithm.initialize(0.0)
    algorithm.start(0.0)
    x = 1.0
    for k in range(5):
        assert list(only_y.fill()) == [K * x] and list(both.fill()) == [K * x, x] and list(algorithm.row) == [x, K * x]
        assert algorithm.do_step(k * H, H, (k + 1) * H) == H
        x += H * K * x
    assert only_y.columns == ["gain.y"] and list(both.fill()) == [K * x, x]
    with pytest.raises(ValueError, match=r"integrator\.u is not read by this exchange plan"):
        algorithm.row_fetch([("integrator", "u")])  # an input nobody records: the plan never reads it


def test_a_row_fetch_holds_a_slower_components_values_between_its_points():
    slaves = [integrator(), gain()]
    algorithm = make_algorithm("gauss-seidel", decimation={"gain": 2}, step_size=H)
    algorithm.setup(wiring(slaves, LOOP), {s.name: s for s in slaves}, [("integrator", "x"), ("gain", "y")])
    y = algorithm.row_fetch([("gain", "y")])
    algorithm.initialize(0.0)
    algorithm.start(0.0)
    seen, full = [list(y.fill())], [list(algorithm.row)]
    for k in range(4):
        algorithm.do_step(k * H, H, (k + 1) * H)
        seen.append(list(y.fill()))
        full.append(list(algorithm.row))
    assert seen == [[row[1]] for row in full]  # the same values as the full row's column
    assert seen[1] == seen[0] and seen[3] == seen[2] and seen[2] != seen[0]  # held between the gain's points
