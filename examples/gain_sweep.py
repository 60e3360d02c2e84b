"""A gain sweep from Python: the PID's surge gain Kp_x over a few values on the paper's Scene 1.

Each value is one run of ``systems/pid.ssd`` through the engine's :func:`orchestrator.execution.simulate`
(the paper's gains, Table 2, with ``controller.Kp_x`` overridden): a structured numpy array with one field
per recorded variable, from which the x tracking error is computed here. For hundreds of runs, or random
draws, write a study file and use ``auv-cosim sweep`` instead (docs/SWEEPS.md): it runs them in parallel
on Dask, computes the paper's metrics and can resume.

    python examples/gain_sweep.py                       # Kp_x = 200, 435 (the paper's), 800; 60 s each
    python examples/gain_sweep.py --values 300 600 --stop-time 20 --plot results/kp_x.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from auv_cosim.cli import main as auv_cosim
from auv_cosim.scenarios import Scenario
from orchestrator import simulate


def sweep(values: list[float], stop_time: float) -> list[tuple[float, np.ndarray]]:
    """(Kp_x, results) of one run per value."""
    scenario = Scenario(scene=1, controller="pid", preset="paper")
    runs = []
    for kp in values:
        results = simulate(scenario.system(), stop_time=stop_time, parameter_sets=scenario.parameter_sets(),
                           parameters={"controller.Kp_x": kp})  # fmt: skip
        runs.append((kp, results))
    return runs


def x_error(results: np.ndarray) -> np.ndarray:
    return results["plant.x"] - results["reference.x_d"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--values", type=float, nargs="+", default=[200.0, 435.0, 800.0], help="Kp_x values [N/m]")
    parser.add_argument("--stop-time", type=float, default=60.0, help="length of each run [s] (default: 60)")
    parser.add_argument("--plot", type=Path, help="also draw the x errors into this PNG")
    args = parser.parse_args(argv)

    auv_cosim(["build", "-q"])  # the project's FMUs, built once (skipped when current)
    runs = sweep(args.values, args.stop_time)
    print(f"{'Kp_x [N/m]':>10}  {'x RMSE [m]':>10}  {'final |x - x_d| [m]':>19}  {'max |tau_u| [N]':>15}")
    for kp, results in runs:
        e = x_error(results)
        print(f"{kp:10.1f}  {np.sqrt(np.mean(e**2)):10.4f}  {abs(e[-1]):19.4f}  "
              f"{np.max(np.abs(results['controller.tau_u'])):15.1f}")  # fmt: skip
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 3.5))
        for kp, results in runs:
            ax.plot(results["time"], x_error(results), label=f"Kp_x = {kp:g} N/m")
        ax.set(xlabel="t [s]", ylabel="x - x_d [m]", title="PID, Scene 1: x tracking error by surge gain")
        ax.grid(alpha=0.3)
        ax.legend()
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=100, bbox_inches="tight")
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
