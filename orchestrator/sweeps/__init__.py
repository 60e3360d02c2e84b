"""Parameter sweeps and Monte Carlo studies on Dask distributed (``auv-cosim sweep``, ``docs/SWEEPS.md``).

One concept per module: the study file and its samples (:mod:`.spec`), the worker side with its
per-process FMU cache (:mod:`.worker`), the results file (:mod:`.store`), the Dask driver
(:mod:`.runner`) and the box plots of the results (:mod:`.plots`).
"""

from .runner import SweepSummary, connect, default_out, local_cluster, run_sweep
from .spec import Sample, Study, StudyError, known_metrics, load_study
from .store import read_rows

__all__ = ["Sample", "Study", "StudyError", "SweepSummary", "connect", "default_out", "known_metrics",
           "load_study", "local_cluster", "read_rows", "run_sweep"]  # fmt: skip
