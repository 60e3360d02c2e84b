"""Benchmark of the co-simulation master against its limits (issue 6). Prints figures, never asserts.

Measured in one run on this machine, medians over repeats:

1. macro steps per second of the closed loop (Scene 1, DLISMC, h = 10 ms, 100 s), three ways: with the
   default recording (every output to results.csv, formatted by a writer process, as ``auv-cosim run``
   does), with the CSV formatted in-process (as ``compare`` workers do), and with no recording;
2. the same closed loop computed by the physics and control cores directly in one Python loop, no FMI
   (the limit for our Python code), and the ratio of 1 to 2;
3. time inside the FMUs' doStep and get/set calls vs the master's own time per step;
4. wall time of the ``compare`` matrix (6 runs) with one worker per core, and the speed-up over running
   them one after another;
5. peak memory (RSS of the whole process tree) of one run and of ``compare``, and of a run 4x longer
   (memory must not grow with the horizon).

Usage: ``.venv/bin/python benchmarks/master_benchmark.py [--repeats 5] [--quick]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestrator.execution import Execution, RunSettings, parameter_overrides  # noqa: E402
from orchestrator.observers import Observer, output_observers  # noqa: E402

SYSTEM = ROOT / "systems" / "dlismc.ssd"
SCENE1 = [ROOT / "systems" / "parameters" / "scene1.ssv", ROOT / "systems" / "parameters" / "dlismc_paper.ssv"]


class LoopTimer(Observer):
    """Times only the stepping (not FMU extraction or set-up): from the first sample (t0, after
    initialization) to the end of the run."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._t0 = None

    def sample(self, n, t, row) -> None:
        if n == 0:
            self._t0 = time.perf_counter()

    def finish(self, status) -> None:
        if self._t0 is not None:
            self.seconds = time.perf_counter() - self._t0


def cosim(stop: float, mode: str, out: Path) -> tuple[float, float]:
    """(loop seconds, whole-run seconds) of one co-simulation; mode: writer, inline, none."""
    settings = RunSettings(stop_time=stop, record=() if mode == "none" else ("*",))
    timer = LoopTimer()
    observers = [timer] if mode == "none" else [timer, *output_observers(out, csv_process=mode == "writer")]
    execution = Execution(SYSTEM, settings, parameter_overrides(SCENE1), observers)
    t0 = time.perf_counter()
    summary = execution.run()
    assert summary.steps == round(stop / 0.01)
    return timer.seconds, time.perf_counter() - t0


def core_loop(stop: float) -> float:
    """The closed loop of the cores in one Python loop (no FMI): same semantics, same numbers."""
    from auv_core.control.dlismc import Dlismc
    from auv_core.control.presets import controller_preset
    from auv_core.disturbance import Disturbance, disturbance_preset
    from auv_core.params import initial_state, vehicle_preset
    from auv_core.plant import Plant
    from auv_core.reference import scene

    h = 0.01
    n_steps = round(stop / h)
    plant = Plant(vehicle_preset(), initial_state(), 1)
    controller = Dlismc(controller_preset("dlismc", "paper"))
    trajectory, disturbance = scene(1), Disturbance(disturbance_preset())
    t0 = time.perf_counter()
    for n in range(n_steps + 1):
        t = n * h
        pos, vel, acc = trajectory(t)
        tau = controller.output(t, plant.state, pos + vel + acc)
        if n == n_steps:
            break
        controller.commit(h)
        plant.step(t, h, tau, disturbance(t))
    return time.perf_counter() - t0


def split_times(stop: float) -> dict[str, float]:
    """Seconds per step inside fmi2DoStep (per FMU) and fmi2Get/SetReal, from an instrumented run: every
    raw FMI function of each instance's library (orchestrator.fmi2) wrapped in a timer."""
    timer = LoopTimer()
    execution = Execution(SYSTEM, RunSettings(stop_time=stop, record=()), parameter_overrides(SCENE1), [timer])
    spent: dict[str, float] = {}
    clock = time.perf_counter
    original_load = execution.load

    def load():
        original_load()
        for inst in execution.instances.values():
            for attr, label in (("DoStep", f"doStep {inst.name}"), ("GetReal", "getReal"), ("SetReal", "setReal")):
                fn = getattr(inst.lib, attr)

                def timed(*args, _fn=fn, _label=label):
                    t0 = clock()
                    status = _fn(*args)
                    spent[_label] = spent.get(_label, 0.0) + clock() - t0
                    return status

                setattr(inst.lib, attr, timed)

    execution.load = load
    execution.run()
    n = round(stop / 0.01)
    out = {k: v / n for k, v in sorted(spent.items())}
    out["total"] = timer.seconds / n
    return out


CORE_LOOP_SCRIPT = """
import sys, time
sys.path.insert(0, {here!r})
from master_benchmark import core_loop
t = time.perf_counter()
for _ in range(3):
    core_loop({stop!r})
print(time.perf_counter() - t)
"""


def hardware_ceiling(stop: float) -> float:
    """Speed-up of N CPU-bound copies of the core loop run at once over one after another (N = cores)."""
    code = CORE_LOOP_SCRIPT.format(here=str(Path(__file__).resolve().parent), stop=stop)
    n = os.cpu_count() or 1

    def batch(k: int) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL) for _ in range(k)]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0

    alone = statistics.median(batch(1) for _ in range(3))
    together = statistics.median(batch(n) for _ in range(3))
    return n * alone / together


def _tree_rss(pid: int) -> int:
    """RSS (bytes) of a process and all its descendants, from /proc (children lists, not a full scan)."""
    page = os.sysconf("SC_PAGE_SIZE")
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        try:
            with open(f"/proc/{p}/statm") as f:
                total += int(f.read().split()[1]) * page
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    stack.extend(int(c) for c in f.read().split())
        except (OSError, ValueError):
            continue
    return total


def wall_time(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def peak_memory(args: list[str]) -> tuple[float, float]:
    """(peak RSS of the process tree in MB, wall seconds) of a command, sampled every 50 ms."""
    err = tempfile.TemporaryFile()
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
    peak = 0
    t0 = time.perf_counter()
    done = threading.Event()

    def watch():
        nonlocal peak
        while not done.is_set():
            peak = max(peak, _tree_rss(proc.pid))
            time.sleep(0.05)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    proc.wait()
    wall = time.perf_counter() - t0
    done.set()
    watcher.join()
    if proc.returncode != 0:
        err.seek(0)
        tail = err.read().decode(errors="replace")[-3000:]
        raise RuntimeError(f"{' '.join(args)} failed with {proc.returncode}:\n{tail}")
    return peak / 2**20, wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="20 s horizon, 3 repeats (a smoke test)")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    stop = 20.0 if args.quick else 100.0
    repeats = 3 if args.quick else args.repeats
    steps = round(stop / 0.01)
    cli = str(Path(sys.executable).parent / "auv-cosim")
    subprocess.run([cli, "build"], check=True, stdout=subprocess.DEVNULL)
    figures: dict[str, object] = {"cores": os.cpu_count(), "horizon_s": stop, "repeats": repeats}
    print(f"machine: {os.cpu_count()} cores, Python {sys.version.split()[0]}; horizon {stop:g} s at h = 10 ms "
          f"({steps} macro steps), medians over {repeats} repeats\n")  # fmt: skip

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cosim(2.0, "none", out)  # warm-up: imports, first extraction
        core = statistics.median(core_loop(stop) for _ in range(repeats))
        results = {}
        for mode in ("writer", "inline", "none"):
            runs = [cosim(stop, mode, out) for _ in range(repeats)]
            results[mode] = (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs))
    print("1. macro steps/s of the closed loop (Scene 1, DLISMC):")
    labels = {"writer": "recording every output, CSV by a writer process (auv-cosim run)",
              "inline": "recording every output, CSV formatted in-process (compare workers)",
              "none": "no recording"}  # fmt: skip
    for mode, (loop, whole) in results.items():
        print(f"   {labels[mode]:68s} {steps / loop:8.0f} steps/s  (loop {loop:.3f} s, whole run {whole:.3f} s)")
        figures[f"steps_per_s_{mode}"] = steps / loop
        figures[f"whole_run_s_{mode}"] = whole
    print(f"   target >= 10,000 steps/s; Scene 1 in {results['writer'][1]:.2f} s (target < 1 s)\n")
    print(f"2. the cores in one Python loop, no FMI:  {steps / core:8.0f} steps/s  ({core:.3f} s)")
    for mode in ("none", "writer"):
        ratio = core / results[mode][0]
        figures[f"ratio_{mode}"] = ratio
        print(f"   ratio 1/2 ({labels[mode].split(',')[0]}): {ratio:.2f}   (target >= 0.6)")
    figures["core_steps_per_s"] = steps / core

    split = split_times(stop)
    total = split.pop("total")
    inside = sum(split.values())
    print(f"\n3. per macro step (instrumented run, no recording): {total * 1e6:.1f} us in all")
    for label, seconds in split.items():
        print(f"   {label:28s} {seconds * 1e6:7.1f} us  {100 * seconds / total:5.1f} %")
    master = total - inside
    print(f"   {'master (the rest)':28s} {master * 1e6:7.1f} us  {100 * master / total:5.1f} %   (target <= 20 %)")
    figures["per_step_us"] = {k: v * 1e6 for k, v in split.items()} | {"master": master * 1e6, "total": total * 1e6}
    figures["master_overhead_fraction"] = master / total

    with tempfile.TemporaryDirectory() as tmp:
        base = [cli, "compare", "--no-build", "--no-plots", "--stop-time", str(stop), "--presets", "paper"]
        # Wall times without the memory sampler (it takes CPU from the workers); memory in runs of its own.
        parallel = [wall_time([*base, "--jobs", str(os.cpu_count()), "--out", f"{tmp}/p{k}"]) for k in range(repeats)]
        serial = [wall_time([*base, "--jobs", "1", "--out", f"{tmp}/s{k}"]) for k in range(repeats)]
        matrix_parallel = statistics.median(
            json.loads((Path(tmp) / f"p{k}" / "compare.json").read_text())["wall_time_s"] for k in range(repeats)
        )
        matrix_serial = statistics.median(
            json.loads((Path(tmp) / f"s{k}" / "compare.json").read_text())["wall_time_s"] for k in range(repeats)
        )
        wall_parallel, wall_serial = statistics.median(parallel), statistics.median(serial)
        print(f"\n4. compare (2 scenes x 3 controllers, {stop:g} s), the whole command: {wall_parallel:.2f} s on "
              f"{os.cpu_count()} workers vs {wall_serial:.2f} s one after another: speed-up "
              f"{wall_serial / wall_parallel:.2f} (target >= 1.8 on 2 cores)")  # fmt: skip
        print(f"   the matrix of runs alone (compare.json): {matrix_parallel:.2f} s vs {matrix_serial:.2f} s: "
              f"speed-up {matrix_serial / matrix_parallel:.2f}")  # fmt: skip
        figures |= {"compare_parallel_s": wall_parallel, "compare_serial_s": wall_serial,
                    "compare_speedup": wall_serial / wall_parallel,
                    "matrix_speedup": matrix_serial / matrix_parallel}  # fmt: skip
        compare_peak = peak_memory([*base, "--jobs", str(os.cpu_count()), "--out", f"{tmp}/mem"])[0]
        ceiling = hardware_ceiling(stop)
        print(f"   the machine's own ceiling: the core loop alone vs {os.cpu_count()} copies at once gives a "
              f"speed-up of {ceiling:.2f} (each copy's CPU time grows when all cores are busy)")  # fmt: skip
        figures["hardware_speedup_ceiling"] = ceiling

        run = [cli, "run", str(SYSTEM), "--no-build", "--no-progress"]
        one = statistics.median(peak_memory([*run, "--stop-time", str(stop), "--out", f"{tmp}/m"])[0] for _ in range(3))
        longer = statistics.median(
            peak_memory([*run, "--stop-time", str(4 * stop), "--out", f"{tmp}/m4"])[0] for _ in range(3)
        )
        print(f"\n5. peak memory (RSS of the process tree): one run {one:.0f} MB ({4 * stop:g} s horizon: "
              f"{longer:.0f} MB; target <= 150 MB and flat in the horizon); compare {compare_peak:.0f} MB")  # fmt: skip
        figures |= {"peak_mb_run": one, "peak_mb_run_4x": longer, "peak_mb_compare": compare_peak}
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
