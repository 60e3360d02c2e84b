"""orchestrator: the auv-cosim co-simulation master on fmpy's FMI 2.0 API, and its command line.

Concepts, one module each (after libcosim's vocabulary): the system description (:mod:`.ssp`), FMU
archives and instances (:mod:`.fmu`), the resolved wiring (:mod:`.wiring`), the stepping algorithms
(:mod:`.algorithms`), the execution that owns instances and clock (:mod:`.execution`) and the
observers that record (:mod:`.observers`); what happens when a step fails (:mod:`.faults`). Built on
them: the paper's comparison matrix (:mod:`.compare`), metrics and figures (:mod:`.metrics`,
:mod:`.plots`), and parameter sweeps on Dask (:mod:`.sweeps`).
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
