"""Other SSP engines driven on our exported archives, shared by tests/test_ssp_archive.py (the checks) and
benchmarks/ssp_tools.py (the figures): libcosim (libcosimpy) on an unpacked archive and Ecos (ecospy) on the
archive itself, each recording Real variables over a fixed-step run."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def libcosim_series(folder: Path, watched: list[tuple[str, str]], stop_time: float, samples: int,
                    ) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """(component, variable) -> (times in int64 nanoseconds, values) of the first ``samples`` samples of each
    watched Real, libcosim running the system in ``folder`` (its base step from our osp annotation) until
    ``stop_time`` s."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_ssp_file(str(folder))
    observer = CosimObserver.create_time_series(buffer_size=samples + 100)
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {(c, v.name.decode()): v.reference for c in {c for c, _ in watched}
            for v in execution.slave_variables(index[c])}  # fmt: skip
    for component, name in watched:
        observer.start_time_series(index[component], refs[component, name], CosimVariableType.REAL)
    if not execution.simulate_until(int(round(stop_time * 1e9))):
        raise RuntimeError(f"libcosim did not simulate {folder} until {stop_time} s")
    series = {}
    for component, name in watched:
        times, _, values = observer.time_series_real_samples(index[component], refs[component, name], from_step=0,
                                                             sample_count=samples)  # fmt: skip
        series[component, name] = (np.array(times), np.array(values))
    return series


def ecos_rows(ssp: Path, names: list[str], steps: int, step_size: float, parameter_set: str | None,
              ) -> tuple[np.ndarray, float]:  # fmt: skip
    """The Reals ``names`` ("component::variable") at the start and after each of ``steps`` steps of Ecos
    running the archive ``ssp`` in process with ``parameter_set`` (Ecos applies a set only when it is named),
    and Ecos's clock at the end. The caller imports ecospy first (to skip where it cannot load)."""
    import ecospy

    ecospy.EcosLib.set_log_level("warn")
    sim = ecospy.EcosSimulation(step_size=step_size, ssp_path=str(ssp))
    try:
        if not sim.init(parameter_set=parameter_set):
            raise RuntimeError(f"Ecos did not initialize {ssp} with parameter set {parameter_set!r}")
        rows = [[sim.get_real(n) for n in names]]
        for _ in range(steps):
            sim.step()
            rows.append([sim.get_real(n) for n in names])
        return np.array(rows), sim.get_time()
    finally:
        sim.terminate()
        sim.free()
