"""orchestrator: the auv-cosim co-simulation master on fmpy's FMI 2.0 API, and its command line.

Concepts, one module each (after libcosim's vocabulary): the system description (:mod:`.ssp`), FMU
archives and instances (:mod:`.fmu`), the resolved wiring (:mod:`.wiring`), the stepping algorithms
(:mod:`.algorithms`), the execution that owns instances and clock (:mod:`.execution`) and the
observers that record (:mod:`.observers`); what happens when a step fails (:mod:`.faults`). Built on
them: the paper's comparison matrix (:mod:`.compare`), metrics and figures (:mod:`.metrics`,
:mod:`.plots`), and parameter sweeps on Dask (:mod:`.sweeps`).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("auv-cosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
