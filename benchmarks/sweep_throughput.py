"""Sweep throughput on a local Dask cluster: samples per second with 1 and 2 worker processes, and the speed-up.

Run from the project root (the FMUs must be built: ``auv-cosim build``)::

    .venv/bin/python benchmarks/sweep_throughput.py [--samples 24] [--stop-time 5] [--repeats 3] [--workers 1 2]

For each cluster size the script starts one LocalCluster, warms it up (every worker loads its FMUs once),
then runs the same sweep ``--repeats`` times and prints the median (and range) of samples per second,
measured from the first submission to the last row written (cluster start-up excluded), and the speed-up
of each size over the first one. The study is the DLISMC system (tuned gains) under random disturbance
phases and amplitudes. Printed, not asserted: the numbers depend on the machine and on what else runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

STUDY = """
[study]
name = "throughput"
analysis = "auv_cosim.metrics:TRACKING"
system = "{system}"
preset = "tuned"
samples = {samples}
seed = 1
stop_time = {stop_time}
step = 0.01
metrics = ["position.iae", "phi.rmse"]

[random]
"disturbance.phase_u" = {{ distribution = "uniform", low = 0.0, high = 6.283185307179586 }}
"disturbance.phase_p" = {{ distribution = "uniform", low = 0.0, high = 6.283185307179586 }}
"disturbance.amplitude_p" = {{ distribution = "uniform", low = 0.5, high = 1.5, relative = true }}
"""


def measure(workers: int, samples: int, stop_time: float, repeats: int, folder: Path) -> dict:
    import distributed

    from orchestrator.sweeps import load_study, local_cluster, read_rows, run_sweep

    spec = folder / f"study_{workers}.toml"
    spec.write_text(textwrap.dedent(STUDY.format(system=ROOT / "systems" / "dlismc.ssd", samples=samples,
                                                 stop_time=stop_time)))  # fmt: skip
    study = load_study(spec)
    t0 = time.perf_counter()
    cluster = local_cluster(workers)
    client = distributed.Client(cluster)
    startup = time.perf_counter() - t0
    rates, per_sample = [], []
    try:
        warm = load_study(spec, samples=2 * workers)
        run_sweep(warm, folder / "warm.csv", client=client, force=True, progress=False, log=None)
        for r in range(repeats):
            out = folder / f"w{workers}_r{r}.csv"
            summary = run_sweep(study, out, client=client, force=True, progress=False, log=None)
            if summary.completed != study.n_samples:
                raise SystemExit(f"{summary.completed} of {study.n_samples} samples completed: {out}")
            rates.append(summary.samples_per_second)
            per_sample.append(statistics.median(row["wall_time_s"] for row in read_rows(out)[1]))
    finally:
        client.close()
        cluster.close()
    return {"workers": workers, "rates": rates, "median": statistics.median(rates),
            "task_s": statistics.median(per_sample), "startup_s": startup}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=24, help="samples per sweep (default 24)")
    parser.add_argument("--stop-time", type=float, default=5.0, help="simulated seconds per sample (default 5)")
    parser.add_argument("--repeats", type=int, default=3, help="sweeps per cluster size (default 3)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="cluster sizes (default 1 2)")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="sweep_bench_") as tmp:
        results = [measure(n, args.samples, args.stop_time, args.repeats, Path(tmp)) for n in args.workers]
    load_after = os.getloadavg()[0]
    base = results[0]["median"]
    print(f"sweep throughput: {args.samples} samples of {args.stop_time:g} s (h = 0.01 s, DLISMC system), "
          f"median of {args.repeats} sweeps per cluster size")  # fmt: skip
    print(f"{'workers':>7} {'samples/s':>10} {'range':>17} {'per sample [s]':>15} {'speed-up':>9} {'start-up [s]':>13}")
    for r in results:
        spread = f"{min(r['rates']):.2f} - {max(r['rates']):.2f}"
        print(f"{r['workers']:>7} {r['median']:>10.2f} {spread:>17} {r['task_s']:>15.3f} {r['median'] / base:>8.2f}x "
              f"{r['startup_s']:>13.1f}")  # fmt: skip
    cores = os.cpu_count() or 1
    print(f"{cores} cores; 1-min load average {load_before:.2f} before, {load_after:.2f} after"
          + (" (other work shares the cores: the speed-up is a lower bound)" if load_before > 0.5 else ""))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
