"""``auv-cosim run --real-time [FACTOR]``: soft real-time pacing by an observer (orchestrator.realtime)."""

from __future__ import annotations

import json
import logging

import pytest
from conftest import ROOT

from auv_cosim.cli import main
from orchestrator.realtime import RealTime, RealTimeError


@pytest.mark.parametrize("factor", [1.0, 2.0])
def test_two_simulated_seconds_take_about_two_seconds_at_factor_1_and_one_at_factor_2(tmp_path, factor, capsys):
    out = tmp_path / "rt"
    code = main(["run", str(ROOT / "systems" / "c" / "pid.ssd"), "--stop-time", "2", "--real-time", str(factor),
                 "-o", str(out), "--no-progress"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    paced = json.loads((out / "run.json").read_text())["real_time"]
    expected = 2.0 / factor
    # Never faster than asked (the pacer sleeps to each deadline); generous above: the machines are shared.
    assert expected - 0.02 <= paced["wall_s"] <= expected + 1.5, paced
    assert paced["factor"] == factor and paced["simulated_s"] == pytest.approx(2.0)
    assert paced["achieved_factor"] == pytest.approx(2.0 / paced["wall_s"])
    assert 0.0 <= paced["largest_lag_s"] < 1.5
    assert "x real time" in capsys.readouterr().out


class FakeClock:
    """A wall clock the test moves: ``step`` seconds of computing per sample, sleeping moves it too."""

    def __init__(self, step: float) -> None:
        self.now, self.step, self.slept = 0.0, step, 0.0

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept += seconds
        self.now += seconds

    def run(self, pacer: RealTime, samples: int, h: float) -> None:
        pacer.start([], {})
        for n in range(samples):
            pacer.sample(n, n * h, ())
            self.now += self.step
        pacer.finish({})


def test_a_run_that_keeps_up_sleeps_to_each_deadline_and_one_that_cannot_says_so_once(caplog):
    fast = FakeClock(step=0.001)  # 1 ms of computing per 10 ms step: waits 9 ms each
    pacer = RealTime(1.0, clock=fast.clock, sleep=fast.sleep)
    fast.run(pacer, 101, 0.01)
    assert pacer.summary["kept"] and pacer.summary["achieved_factor"] == pytest.approx(1.0, rel=0.02)
    assert fast.slept == pytest.approx(100 * 0.009, rel=0.02)

    slow = FakeClock(step=0.02)  # 20 ms per 10 ms step: falls behind by 10 ms a step
    pacer = RealTime(1.0, clock=slow.clock, sleep=slow.sleep)
    with caplog.at_level(logging.WARNING, logger="orchestrator.realtime"):
        slow.run(pacer, 101, 0.01)
    warnings = [r for r in caplog.records if "cannot keep 1 x real time" in r.getMessage()]
    assert len(warnings) == 1 and slow.slept == 0.0
    assert not pacer.summary["kept"] and pacer.summary["largest_lag_s"] == pytest.approx(1.0, rel=0.05)
    assert pacer.summary["achieved_factor"] == pytest.approx(0.5, rel=0.02)

    strict = FakeClock(step=0.02)
    with pytest.raises(RealTimeError, match="behind the wall clock") as error:
        strict.run(RealTime(1.0, strict=True, clock=strict.clock, sleep=strict.sleep), 101, 0.01)
    assert error.value.time == pytest.approx(0.11)  # the first sample more than 0.1 s late


def test_a_strict_run_that_cannot_keep_up_fails_and_says_where(tmp_path, capsys):
    out = tmp_path / "rt"
    # 100 s at 1e5 times real time is 1 ms of wall time: 10,000 steps of the Python FMUs cannot keep up on
    # any machine (at factor 1000, 20 s, an idle machine kept within the 0.1 s lag it tolerates)
    code = main(["run", str(ROOT / "systems" / "pid.ssd"), "--stop-time", "100", "--real-time", "100000",
                 "--real-time-strict", "-o", str(out), "--no-progress"])  # fmt: skip
    assert code == 1
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed" and "behind the wall clock" in record["error"]["message"]
    assert record["real_time"]["factor"] == 100000 and not record["real_time"]["kept"]
    assert "--real-time-strict" in capsys.readouterr().err


def test_a_factor_that_is_not_positive_is_refused_before_any_output(tmp_path, capsys):
    out = tmp_path / "rt"
    assert main(["run", str(ROOT / "systems" / "c" / "pid.ssd"), "--real-time", "0", "-o", str(out)]) == 1
    assert "real-time factor 0.0 must be a positive number" in capsys.readouterr().err and not out.exists()
