"""orchestrator: the domain-free co-simulation engine of auv-cosim, for FMI 2.0 and 3.0 co-simulation FMUs
(fmpy reads their model descriptions; :mod:`.fmi2` and :mod:`.fmi3` call their libraries).

The names below are its public API (``from orchestrator import simulate``; docs/API.md shows each in use).
They are imported when first used, so that ``import orchestrator`` (and the command line's start-up) costs
nothing: the engine itself takes about 0.4 s to import (numpy, fmpy, lxml).

Concepts, one module each (after libcosim's vocabulary): the system description (:mod:`.ssp`, and
:mod:`.systems` for one FMU on its own), the run's settings (:mod:`.settings`), FMU archives and instances
(:mod:`.fmu`), the resolved wiring (:mod:`.wiring`), the exchange of values at a communication point
(:mod:`.exchange`), the stepping algorithms (:mod:`.algorithms`), the execution that owns instances, clock,
algorithm and observers (:mod:`.execution`), the observers that record (:mod:`.observers`), the run record
and the result of a run (:mod:`.run_record`); what happens when a step fails (:mod:`.faults`) and on a
signal (:mod:`.signals`). Built on them: SSP archives (:mod:`.ssp_archive`), checks of FMUs and systems
(:mod:`.validate`), unit tests of one FMU (:mod:`.testing`), and studies of many runs on Dask, sweeps and
tuning (:mod:`.sweeps`). The command line, the paper's comparison matrix, its metrics and figures belong to
the application, the package ``auv_cosim``, of which this package imports nothing.
"""

from __future__ import annotations

_EXPORTS = {
    # running a system
    "simulate": "execution",
    "run_system": "execution",
    "Execution": "execution",
    "RunSettings": "settings",
    "RunPlan": "settings",
    "plan_run": "settings",
    "RunResult": "run_record",
    # reading and writing systems
    "read_system": "systems",
    "single_fmu_system": "systems",
    "SystemDescription": "ssp",
    "read_ssd": "ssp",
    "read_ssv": "ssp",
    "write_ssd": "ssp",
    "write_ssv": "ssp",
    "parameter_overrides": "ssp",
    "SspArchive": "ssp_archive",
    "export_ssp": "ssp_archive",
    "FmuArchive": "fmu",
    # the algorithm registry
    "ALGORITHMS": "algorithms",
    "DEFAULT_ALGORITHM": "algorithms",
    "register": "algorithms",
    "make_algorithm": "algorithms",
    "Slave": "slave",
    "TypedBuffer": "slave",
    "FakeSlave": "fake_slave",
    # observers and results
    "Observer": "observers",
    "MemoryRecorder": "observers",
    "ProgressBar": "observers",
    "output_observers": "observers",
    "read_results": "results",
    "read_run_info": "results",
    # checks
    "validate_paths": "validate",
    "FmuUnderTest": "testing",
    "assert_matches_reference": "testing",
    # errors
    "CosimError": "errors",
    "SystemFileError": "errors",
    "FmuLoadError": "errors",
    "ParameterError": "errors",
    "FmuCallError": "errors",
    "DivergenceError": "errors",
    "StepTimeoutError": "errors",
    "InterruptedRun": "errors",
    "RecordingError": "observers",
}
"""Each public name and the module (of this package) that defines it: the one list, read by ``__all__``,
:func:`__getattr__` and docs/API.md's test."""

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    """A public name, imported from its module when first asked for (and kept); ``__version__`` read from the
    installed distribution (importlib.metadata costs tens of milliseconds, which every command would pay)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("auv-cosim")
        except PackageNotFoundError:  # running from a source tree that is not installed
            value = "0+unknown"
    elif name in _EXPORTS:
        from importlib import import_module

        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
