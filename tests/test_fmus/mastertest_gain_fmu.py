"""MasterTestGain.fmu: y = k u at the same instant (direct feedthrough), plus an Integer port: a test block."""

from auvfmu import AuvSlave


class MasterTestGain(AuvSlave):
    description = "test block: gain y = k u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", -1.0, "gain", tunable=True, unit="1")
        self._u = self.input("u", 0.0, "input", unit="1")
        self._y = self.output("y", "output", depends_on=("u",), unit="1")
        # Integer ports, for the type checks of connections and non-Real exchange: count_out = count_in + 1.
        self._count_in = self.input("count_in", 0, "an integer input")
        self._count_out = self.output("count_out", "count_in + 1", depends_on=("count_in",), start=0)

    def update_feedthrough(self):
        v = self.values
        v[self._y] = self.value("k") * v[self._u]
        v[self._count_out] = v[self._count_in] + 1

    def advance(self, time, step):
        pass
