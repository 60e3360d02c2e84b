"""MasterTestIntegrator.fmu: x' = u under a held input, integrated exactly (x += h*u): a test block.

Fault knobs for the master's tests: ``nan_at`` makes x NaN from that time on, ``fail_at`` raises inside
doStep (pythonfmu reports fmi2Fatal), ``discard_at`` returns Discard for steps ending after it that are
longer than ``max_step``, ``hang_at`` spins forever in Python.
"""

import math

from auvfmu import AuvSlave


class MasterTestIntegrator(AuvSlave):
    description = "test block: integrator x' = u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("x0", 1.0, "initial state", unit="1")
        self.parameter("nan_at", math.inf, "time from which x is NaN", unit="s")
        self.parameter("fail_at", math.inf, "time at which doStep raises", unit="s")
        self.parameter("discard_at", math.inf, "from this time on, doStep returns Discard for long steps", unit="s")
        self.parameter("max_step", 0.0, "the longest step accepted after discard_at", unit="s")
        self.parameter("hang_at", math.inf, "time at which doStep never returns (a busy loop in Python)", unit="s")
        self._u = self.input("u", 0.0, "rate", unit="1/s")
        self._n_in = None
        self._x = self.output("x", "state", unit="1")
        self.x = 0.0

    def initialize_model(self):
        self.x = self.value("x0")
        self.values[self._x] = self.x

    def advance(self, time, step):
        end = time + step
        if end > self.value("fail_at"):
            raise RuntimeError(f"deliberate failure for the test at t = {time}")
        self.x += step * self.values[self._u]
        self.values[self._x] = math.nan if end >= self.value("nan_at") else self.x

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.value("discard_at") and step_size > self.value("max_step"):
            return False
        if current_time + step_size > self.value("hang_at"):
            while True:
                pass
        return super().do_step(current_time, step_size)

    def hidden_state(self):
        return {"x": self.x}

    def restore_hidden_state(self, state):
        if state:
            self.x = state["x"]
