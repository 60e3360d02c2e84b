"""Parameter sweeps and Monte Carlo studies on Dask distributed (``auv-cosim sweep``, ``docs/SWEEPS.md``).

One concept per module: the study file and its samples (:mod:`.spec`), what a run records and computes
(:mod:`.analysis`), the worker side with its per-process FMU cache (:mod:`.worker`) and the files it gets
by content (:mod:`.content`), the results file (:mod:`.store`), the Dask driver (:mod:`.runner`) and
tuning by optimisation over runs (:mod:`.optimise`). The box plots of the results are the application's
(``auv_cosim.sweep_plots``).
"""

from .analysis import COLUMN_STATISTICS, Analysis, ColumnStatistics
from .runner import SweepSummary, connect, default_out, local_cluster, run_sweep
from .spec import Sample, Study, StudyError, load_study
from .store import read_rows

__all__ = ["COLUMN_STATISTICS", "Analysis", "ColumnStatistics", "Sample", "Study", "StudyError", "SweepSummary",
           "connect", "default_out", "load_study", "local_cluster", "read_rows", "run_sweep"]  # fmt: skip
