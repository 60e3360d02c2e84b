"""Small systems of the master's test blocks (tests/test_fmus), written as SSP files."""

from __future__ import annotations

from pathlib import Path

from orchestrator.ssp import write_ssd
from orchestrator.ssp_archive import fmu_connectors


def loop_system(path: Path, blocks, gains=(-0.5,), stop=10.0, step=0.1, algorithm=None, integrator=None,
                integrator_fmu: str = "MasterTestIntegrator", declare_connectors: bool = False,
                **options) -> Path:  # fmt: skip
    """integrator.x -> gain1 -> ... -> gainN -> integrator.u (and an Integer chain count_in -> count_out).

    ``declare_connectors``: every component's connectors declared (as other SSP tools need them); ``options``
    go to :func:`orchestrator.ssp.write_ssd` (``component_steps``, ...)."""
    components = {"integrator": str(blocks[integrator_fmu])}
    connections = []
    source = ("integrator", "x")
    for i, _ in enumerate(gains, start=1):
        components[f"gain{i}"] = str(blocks["MasterTestGain"])
        connections.append((*source, f"gain{i}", "u"))
        if i < len(gains):
            connections.append((f"gain{i}", "count_out", f"gain{i + 1}", "count_in"))
        source = (f"gain{i}", "y")
    connections.append((*source, "integrator", "u"))
    parameters = {f"gain{i}": {"k": k} for i, k in enumerate(gains, start=1)}
    parameters["gain1"]["count_in"] = 0
    parameters["integrator"] = {"x0": 1.0, **(integrator or {})}
    if declare_connectors:
        options["connectors"] = {name: fmu_connectors(source) for name, source in components.items()}
    write_ssd(path, "loop", components, connections, parameters, stop_time=stop, step_size=step, algorithm=algorithm,
              **options)  # fmt: skip
    return path
