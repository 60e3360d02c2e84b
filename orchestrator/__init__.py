"""orchestrator: the domain-free co-simulation engine of auv-cosim, for FMI 2.0 and 3.0 co-simulation FMUs
(fmpy reads their model descriptions; :mod:`.fmi2` and :mod:`.fmi3` call their libraries).

Concepts, one module each (after libcosim's vocabulary): the system description (:mod:`.ssp`), FMU
archives and instances (:mod:`.fmu`), the resolved wiring (:mod:`.wiring`), the exchange of values at a
communication point (:mod:`.exchange`), the stepping algorithms (:mod:`.algorithms`), the execution that
owns instances and clock (:mod:`.execution`) and the observers that record (:mod:`.observers`); what
happens when a step fails (:mod:`.faults`). Built on them: SSP archives (:mod:`.ssp_archive`), checks of
FMUs and systems (:mod:`.validate`), unit tests of one FMU (:mod:`.testing`), and studies of many runs on
Dask, sweeps and tuning (:mod:`.sweeps`). The command line, the paper's comparison matrix, its metrics and
figures belong to the application, the package ``auv_cosim``, of which this package imports nothing.
"""



def __getattr__(name: str) -> str:
    """``__version__``, looked up when first asked for: importing importlib.metadata and reading the
    installed distribution costs tens of milliseconds, which every command would pay at start-up."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("auv-cosim")
    except PackageNotFoundError:  # running from a source tree that is not installed
        value = "0+unknown"
    globals()["__version__"] = value
    return value
