"""The controllers of the paper as sampled-data cores, free of FMI (docs/MODEL.md section 7).

``dlismc`` (dual-loop integral sliding mode, 7.1), ``pid`` (single loop, 7.2) and ``dlpid`` (dual-loop PID,
7.3), their shared building blocks in ``common`` and their parameter presets (``data/controllers.toml``)
in ``presets``. Each controller samples at t_n: ``output(t_n, measured, reference)`` returns the thrust
without changing the state, ``commit(h)`` advances the state over the step to t_n + h.
"""

from .dlismc import Dlismc
from .dlpid import Dlpid
from .pid import Pid
from .presets import controller_preset, make_controller

__all__ = ["Dlismc", "Dlpid", "Pid", "controller_preset", "make_controller"]
