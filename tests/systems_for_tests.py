"""Small systems of the master's test blocks (tests/test_fmus), written as SSP files."""

from __future__ import annotations

from pathlib import Path

from orchestrator.ssp import write_ssd


def loop_system(path: Path, blocks, gains=(-0.5,), stop=10.0, step=0.1, algorithm=None, integrator=None,
                integrator_fmu: str = "MasterTestIntegrator") -> Path:  # fmt: skip
    """integrator.x -> gain1 -> ... -> gainN -> integrator.u (and an Integer chain count_in -> count_out)."""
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
    write_ssd(path, "loop", components, connections, parameters, stop_time=stop, step_size=step, algorithm=algorithm)
    return path
