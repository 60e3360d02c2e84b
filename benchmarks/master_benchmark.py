"""Speed of the co-simulation against what users would use instead (issue 17) and against its own limits
(issue 6). Prints figures, never asserts.

The case is Scene 1 under the DLISMC with its ``tuned`` gains, h = 10 ms. (The ``paper`` gains make the
position loop a relay: two correct implementations part after about a second, RELAY_HORIZON in
auv_cosim/verification/agreement.py, so the independent script could not be checked against them; the cost
of a step does not depend on the gains.) Measured in one run:

1. **Whole processes against a plain numpy script** (``benchmarks/numpy_closed_loop.py``: numpy arrays, RK4
   in the loop, every signal logged into a preallocated array and saved): medians of ``--repeats``
   alternating rounds, wall and CPU time (user + system of the process and its children), the load
   average before and after. ``auv-cosim run`` records every output to results.csv, as by default;
   ``simulate()`` in a script keeps every output in memory and saves it as .npy, as the numpy script does.
   a. the Python-FMU system (``systems/dlismc.ssd``), 100 s: the ratio script / co-simulation (goal >= 2.0);
   b. the all-C system (``systems/c/dlismc.ssd``), 1000 s (goal >= 10);
   c. start-up: the same commands for one step, with ``--no-build`` (the runs above) and without (the
      staleness check of every FMU that ``auv-cosim run`` makes by default);
   d. agreement: the script's log against each run's results.csv, the 12 states to 1e-9 (m, rad, m/s,
      rad/s; they agree to about 1e-14: an independent implementation, other roundings).
2. **In-process figures of the loop** (Python system): macro steps per second with the CSV formatted by a
   writer process, in-process, and with no recording; the same closed loop computed by the cores directly
   in one Python loop, no FMI (the limit for our Python code) and the ratio (target >= 0.6).
3. **Where a step goes**, for the Python and the C systems: an instrumented run times every fmi2DoStep,
   fmi2GetReal and fmi2SetReal (ctypes call and FMU together); the master's own work is the uninstrumented
   step minus that time.
4. **The robustness study on the C FMUs** (``studies/robustness_c.toml``, 600 runs of 100 s), the whole
   ``auv-cosim sweep`` command once (goal < 60 s on 2 cores), and its metrics against the Python study's
   (``studies/robustness.toml``) on its first draws.
5. ``compare`` (6 runs) on all cores against one after another, and the machine's own ceiling.
6. Peak memory (RSS of the process tree) of a run, of a run 4x longer (flat in the horizon) and of compare.

Every process of 1 and 4 keeps its bytecode in a temporary cache (PYTHONPYCACHEPREFIX), as an installed
package has it, whatever PYTHONDONTWRITEBYTECODE says; each command runs once to warm up.

Usage: ``.venv/bin/python benchmarks/master_benchmark.py [--repeats 5] [--quick] [--only 1 3] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from orchestrator.execution import Execution, RunSettings, parameter_overrides  # noqa: E402
from orchestrator.observers import Observer, output_observers  # noqa: E402

H = 0.01
PRESET = "tuned"
PY_SYSTEM = ROOT / "systems" / "dlismc.ssd"
C_SYSTEM = ROOT / "systems" / "c" / "dlismc.ssd"
NUMPY_SCRIPT = ROOT / "benchmarks" / "numpy_closed_loop.py"
STATES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
AGREEMENT = 1e-9  # m, rad, m/s, rad/s: the script is an independent implementation (about 1e-14 found)
CLI = str(Path(sys.executable).parent / "auv-cosim")


def parameter_sets(system: Path) -> list[Path]:
    folder = system.parent / "parameters"
    return [folder / "scene1.ssv", folder / f"dlismc_{PRESET}.ssv"]


# ------------------------------------------------------------------------------------- whole processes
def child_env(cache: Path) -> dict[str, str]:
    """The environment of a measured process: bytecode cached as in an installation."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def timed(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process and its children) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, args))} failed with {proc.returncode}:\n{proc.stderr[-3000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def alternating(commands: dict[str, list[str]], repeats: int, env: dict[str, str]) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) of each command over ``repeats`` rounds, each round running every command once, in
    an order rotated from round to round (so slow phases of a shared machine hit every command alike)."""
    names = list(commands)
    for name in names:  # warm-up: bytecode, page cache
        timed(commands[name], env)
    runs: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    for r in range(repeats):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            runs[name].append(timed(commands[name], env))
    return {n: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for n, v in runs.items()}


def run_command(system: Path, stop: float, out: Path, build: bool = False) -> list[str]:
    sets = [a for p in parameter_sets(system) for a in ("-p", str(p))]
    return [CLI, "run", str(system), *sets, "--stop-time", str(stop), "--no-progress", "--force",
            "--out", str(out), *(() if build else ("--no-build",))]  # fmt: skip


SIMULATE = """
import sys
import numpy as np
from orchestrator.execution import simulate
system, out, stop, *sets = sys.argv[1:]
np.save(out, simulate(system, parameter_sets=sets, stop_time=float(stop)))
"""


def simulate_command(system: Path, stop: float, out: Path) -> list[str]:
    """A user's script on our Python API: ``simulate()`` keeps every output in memory, like the numpy script's
    log, and saves it as .npy (no CSV text)."""
    return [sys.executable, "-c", SIMULATE, str(system), str(out), str(stop), *map(str, parameter_sets(system))]


def numpy_command(stop: float, out: Path) -> list[str]:
    return [sys.executable, str(NUMPY_SCRIPT), "--stop-time", str(stop), "--preset", PRESET, "--out", str(out)]


def agreement(log: Path, run: Path) -> float:
    """Largest |script - co-simulation| over the 12 states at every sample."""
    from orchestrator.results import read_results

    sys.path.insert(0, str(NUMPY_SCRIPT.parent))
    from numpy_closed_loop import COLUMNS

    script = np.load(log)
    cosim = np.load(run) if run.suffix == ".npy" else read_results(run)
    if len(script) != len(cosim) or np.any(script[:, 0] != cosim["time"]):
        raise RuntimeError(f"{log} and {run} do not hold the same time points")
    return max(float(np.max(np.abs(script[:, COLUMNS.index(s)] - cosim[f"plant.{s}"]))) for s in STATES)


def versus_numpy(stop: float, long_stop: float, repeats: int, tmp: Path, figures: dict) -> None:
    env = child_env(tmp / "pycache")
    load = os.getloadavg()
    commands = {
        "numpy": numpy_command(stop, tmp / "numpy.npy"),
        "python": run_command(PY_SYSTEM, stop, tmp / "python"),
        "python_simulate": simulate_command(PY_SYSTEM, stop, tmp / "python_simulate.npy"),
        "numpy_long": numpy_command(long_stop, tmp / "numpy_long.npy"),
        "c_long": run_command(C_SYSTEM, long_stop, tmp / "c_long"),
        "c_long_simulate": simulate_command(C_SYSTEM, long_stop, tmp / "c_long_simulate.npy"),
    }
    startup = {
        "python": run_command(PY_SYSTEM, H, tmp / "s_python"),
        "python_build_check": run_command(PY_SYSTEM, H, tmp / "s_python_b", build=True),
        "c": run_command(C_SYSTEM, H, tmp / "s_c"),
        "c_build_check": run_command(C_SYSTEM, H, tmp / "s_c_b", build=True),
        "numpy": numpy_command(H, tmp / "s_numpy.npy"),
    }
    runs = alternating(commands, repeats, env)
    starts = alternating(startup, repeats, env)
    load_after = os.getloadavg()
    print(f"1. whole processes, medians of {repeats} alternating rounds (1-min load average {load[0]:.2f} before, "
          f"{load_after[0]:.2f} after, on {os.cpu_count()} cores); wall s (CPU s):")  # fmt: skip

    def line(label: str, key: str, source: dict) -> None:
        wall, cpu = source[key]
        print(f"   {label:60s} {wall:7.2f} s  ({cpu:6.2f} s CPU)")

    ratios = {}
    for part, system, horizon, key, goal in (
        ("a", "the Python-FMU system (systems/dlismc.ssd)", stop, "python", 2),
        ("b", "the all-C system (systems/c/dlismc.ssd)", long_stop, "c_long", 10),
    ):
        base = "numpy" if key == "python" else "numpy_long"
        print(f"   {part}. {system}, {horizon:g} s")
        line("numpy script", base, runs)
        for variant, label in (
            ("", "auv-cosim run (every output to results.csv)"),
            ("_simulate", "simulate() in a script (every output in memory, to .npy)"),
        ):
            line(label, key + variant, runs)
            wall, cpu = (runs[base][k] / runs[key + variant][k] for k in (0, 1))
            ratios[key + variant] = wall
            print(f"      ratio script / {label.split(' (')[0]}: {wall:.2f} wall, {cpu:.2f} CPU   (goal >= {goal})")
    ratio_py, ratio_c = ratios["python"], ratios["c_long"]
    print("   c. start-up (the same commands for one step):")
    line("numpy script", "numpy", starts)
    for key, label in (("python", "Python FMUs"), ("c", "C FMUs")):
        line(f"auv-cosim run, {label}, --no-build", key, starts)
        check = starts[f"{key}_build_check"][0] - starts[key][0]
        print(f"   {'  + the build check of auv-cosim run without --no-build':60s} {check:+7.2f} s")
    with_check = runs["numpy"][0] / (runs["python"][0] + starts["python_build_check"][0] - starts["python"][0])
    print(f"   the ratio of a. with the build check: {with_check:.2f}")
    pairs = {"python": "numpy", "python_simulate.npy": "numpy", "c_long": "numpy_long",
             "c_long_simulate.npy": "numpy_long"}  # fmt: skip
    errors = {k: agreement(tmp / f"{n}.npy", tmp / k) for k, n in pairs.items()}
    print(f"   d. agreement of the script with the co-simulation, max |difference| of the 12 states: "
          f"{max(errors['python'], errors['python_simulate.npy']):.1e} (Python FMUs), "
          f"{max(errors['c_long'], errors['c_long_simulate.npy']):.1e} (C FMUs, {long_stop:g} s); tolerance "
          f"{AGREEMENT:g}: {'met' if max(errors.values()) <= AGREEMENT else 'NOT MET'}\n")  # fmt: skip
    figures["whole_process"] = {"load": [load[0], load_after[0]], "runs": runs, "startup": starts,
                                "ratio_python": ratio_py, "ratio_c": ratio_c, "ratio_python_with_build_check":
                                with_check, "agreement": errors}  # fmt: skip


# ---------------------------------------------------------------------------------------- in-process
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


def cosim(stop: float, mode: str, out: Path, system: Path = PY_SYSTEM) -> tuple[float, float]:
    """(loop seconds, whole-run seconds) of one co-simulation; mode: writer, inline, none."""
    settings = RunSettings(stop_time=stop, record=() if mode == "none" else ("*",))
    timer = LoopTimer()
    observers = [timer] if mode == "none" else [timer, *output_observers(out, csv_process=mode == "writer")]
    execution = Execution(system, settings, parameter_overrides(parameter_sets(system)), observers)
    t0 = time.perf_counter()
    summary = execution.run()
    assert summary.steps == round(stop / H)
    return timer.seconds, time.perf_counter() - t0


def core_loop(stop: float) -> float:
    """The closed loop of the cores in one Python loop (no FMI): same semantics, same numbers."""
    from auv_core.control.dlismc import Dlismc
    from auv_core.control.presets import controller_preset
    from auv_core.disturbance import Disturbance, disturbance_preset
    from auv_core.params import initial_state, vehicle_preset
    from auv_core.plant import Plant
    from auv_core.reference import scene

    n_steps = round(stop / H)
    plant = Plant(vehicle_preset(), initial_state(), 1)
    controller = Dlismc(controller_preset("dlismc", PRESET))
    trajectory, disturbance = scene(1), Disturbance(disturbance_preset())
    t0 = time.perf_counter()
    for n in range(n_steps + 1):
        t = n * H
        pos, vel, acc = trajectory(t)
        tau = controller.output(t, plant.state, pos + vel + acc)
        if n == n_steps:
            break
        controller.commit(H)
        plant.step(t, H, tau, disturbance(t))
    return time.perf_counter() - t0


def in_process(stop: float, repeats: int, figures: dict) -> None:
    steps = round(stop / H)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cosim(2.0, "none", out)  # warm-up: imports, first extraction
        core = statistics.median(core_loop(stop) for _ in range(repeats))
        results = {}
        for mode in ("writer", "inline", "none"):
            runs = [cosim(stop, mode, out) for _ in range(repeats)]
            results[mode] = (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs))
    print(f"2. macro steps/s of the closed loop in-process (Python FMUs, {stop:g} s, medians of {repeats}):")
    labels = {"writer": "recording every output, CSV by a writer process (auv-cosim run)",
              "inline": "recording every output, CSV formatted in-process (compare workers)",
              "none": "no recording"}  # fmt: skip
    for mode, (loop, whole) in results.items():
        print(f"   {labels[mode]:68s} {steps / loop:8.0f} steps/s  (loop {loop:.3f} s, whole run {whole:.3f} s)")
        figures[f"steps_per_s_{mode}"] = steps / loop
        figures[f"whole_run_s_{mode}"] = whole
    print(f"   the cores in one Python loop, no FMI: {steps / core:8.0f} steps/s  ({core:.3f} s)")
    for mode in ("none", "writer"):
        ratio = core / results[mode][0]
        figures[f"ratio_{mode}"] = ratio
        print(f"   ratio of the co-simulation ({labels[mode].split(',')[0]}) to the cores' loop: {ratio:.2f}"
              "   (target >= 0.6)")  # fmt: skip
    figures["core_steps_per_s"] = steps / core
    print()


def _timer(spent: dict[str, float], calls: dict[str, int], label: str, fn):
    """``fn`` wrapped so that the time inside each call and the number of calls add up under ``label``."""
    clock = time.perf_counter

    def timed_call(*args):
        t0 = clock()
        status = fn(*args)
        spent[label] = spent.get(label, 0.0) + clock() - t0
        calls[label] = calls.get(label, 0) + 1
        return status

    return timed_call


def timer_overhead(n: int = 200_000) -> tuple[float, float]:
    """(seconds the timer adds outside the timed region per call, seconds it adds inside), from a C function
    that does nothing (libc's labs through a prototype without argument types, as the hot FMI calls are made)."""
    import ctypes

    labs = ctypes.CFUNCTYPE(ctypes.c_long)(ctypes.cast(ctypes.CDLL(None).labs, ctypes.c_void_p).value)
    one = ctypes.c_long(1)
    spent: dict[str, float] = {}
    wrapped = _timer(spent, {}, "labs", labs)
    best = (float("inf"), 0.0, float("inf"))
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            labs(one)
        direct = time.perf_counter() - t0
        spent.clear()
        t0 = time.perf_counter()
        for _ in range(n):
            wrapped(one)
        total = time.perf_counter() - t0
        best = min(best, (total, spent["labs"], direct))
    total, inside, direct = best
    return (total - inside) / n, max(0.0, inside - direct) / n


def split_times(system: Path, stop: float) -> tuple[float, dict[str, float], dict[str, float]]:
    """Loop seconds per step, and seconds and calls per step inside fmi2DoStep (per FMU) and fmi2Get/SetReal,
    from an instrumented run: every bare FMI function of each instance's library (orchestrator.fmi2) wrapped
    in a timer."""
    timer = LoopTimer()
    execution = Execution(system, RunSettings(stop_time=stop, record=()), parameter_overrides(parameter_sets(system)),
                          [timer])  # fmt: skip
    spent: dict[str, float] = {}
    calls: dict[str, int] = {}
    original_load = execution.load

    def load():
        original_load()
        for inst in execution.instances.values():
            for attr, label in (("DoStep", f"doStep {inst.name}"), ("GetReal", "getReal"), ("SetReal", "setReal")):
                setattr(inst.lib.bare, attr, _timer(spent, calls, label, getattr(inst.lib.bare, attr)))

    execution.load = load
    execution.run()
    n = round(stop / H)
    return timer.seconds / n, {k: v / n for k, v in sorted(spent.items())}, {k: v / n for k, v in sorted(calls.items())}


def step_profile(stop: float, long_stop: float, repeats: int, figures: dict) -> None:
    outside, inside = timer_overhead()
    print(f"3. where a macro step goes (no recording): {repeats} instrumented runs, the least disturbed; the "
          f"timer's own cost is taken out ({outside * 1e9:.0f} ns per call outside the timed call, "
          f"{inside * 1e9:.0f} ns inside):")  # fmt: skip
    for label, system, horizon in (("Python FMUs", PY_SYSTEM, stop), ("C FMUs", C_SYSTEM, long_stop / 5)):
        with tempfile.TemporaryDirectory() as tmp:
            cosim(1.0, "none", Path(tmp), system)
            plain = min(cosim(horizon, "none", Path(tmp), system)[0] for _ in range(repeats)) / round(horizon / H)
            total, spent, calls = min((split_times(system, horizon) for _ in range(repeats)), key=lambda r: r[0])
        n_calls = sum(calls.values())
        spent = {k: v - calls[k] * inside for k, v in spent.items()}
        master = total - sum(spent.values()) - n_calls * (outside + inside)
        step = total - n_calls * (outside + inside)  # the step as it is without the timers
        print(f"   {label} ({horizon:g} s): {step * 1e6:.1f} us per step in all ({plain * 1e6:.1f} us measured in "
              "runs without the timers)")  # fmt: skip
        for key, seconds in spent.items():
            per_call = seconds / calls[key]
            print(f"     {key:26s} {seconds * 1e6:7.1f} us  {100 * seconds / step:5.1f} %  "
                  f"({calls[key]:.0f} calls, {per_call * 1e6:.2f} us each)")  # fmt: skip
        print(f"     {'master (the rest)':26s} {master * 1e6:7.1f} us  {100 * master / step:5.1f} %  "
              f"({n_calls:.0f} FMI calls per step)")  # fmt: skip
        figures[f"per_step_us_{label.split()[0].lower()}"] = {
            **{k: v * 1e6 for k, v in spent.items()}, "master": master * 1e6, "total": step * 1e6,
            "uninstrumented": plain * 1e6, "calls": calls}  # fmt: skip
    print()


# ------------------------------------------------------------------------------------------- studies
def robustness_study(draws: int | None, python_draws: int, tmp: Path, figures: dict) -> None:
    from orchestrator.sweeps import read_rows

    env = child_env(tmp / "pycache")
    study_c, study_py = ROOT / "studies" / "robustness_c.toml", ROOT / "studies" / "robustness.toml"
    base = [CLI, "sweep", "--no-build", "--no-progress", "--force"]
    timed([*base, str(study_c), "--samples", "2", "--out", str(tmp / "warm.csv")], env)
    load = os.getloadavg()
    some = ["--samples", str(draws)] if draws else []
    wall, cpu = timed([*base, str(study_c), *some, "--out", str(tmp / "c.csv")], env)
    load_after = os.getloadavg()
    wall_py, _ = timed([*base, str(study_py), "--samples", str(python_draws), "--out", str(tmp / "py.csv")], env)
    _, rows_c = read_rows(tmp / "c.csv")
    meta, rows_py = read_rows(tmp / "py.csv")
    by_sample = {r["sample"]: r for r in rows_c}
    worst, compared = 0.0, 0
    for row in rows_py:
        other = by_sample[row["sample"]]
        assert other["case"] == row["case"]
        for metric in meta["study"]["metrics"]:
            a, b = row[metric], other[metric]
            if a is None or b is None or a != a or b != b:  # a metric with no value (NaN) must match one
                worst = max(worst, 0.0 if (a is None or a != a) and (b is None or b != b) else float("inf"))
                continue
            worst = max(worst, abs(a - b) / max(abs(a), abs(b), 1e-300))
            compared += 1
    completed = sum(r["status"] == "completed" for r in rows_c)
    per_run = statistics.median(r["wall_time_s"] for r in rows_c)
    print(f"4. the robustness study on the C FMUs (studies/robustness_c.toml, {len(rows_c)} runs of 100 s, "
          f"{completed} completed), the whole auv-cosim sweep: {wall:.1f} s wall ({cpu:.1f} s CPU) on "
          f"{os.cpu_count()} cores, load {load[0]:.2f} before, {load_after[0]:.2f} after (goal < 60 s); "
          f"a run takes {per_run:.3f} s in its worker (median)")  # fmt: skip
    print(f"   the Python study on its first {python_draws} draws ({len(rows_py)} runs, {wall_py:.1f} s): "
          f"largest relative difference of {compared} metric values {worst:.1e} "
          f"({'bit for bit' if worst == 0 else 'differs'})\n")  # fmt: skip
    figures["robustness_c"] = {"wall_s": wall, "cpu_s": cpu, "runs": len(rows_c), "completed": completed,
                               "per_run_s": per_run, "load": [load[0], load_after[0]],
                               "max_relative_difference_to_python": worst}  # fmt: skip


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


def compare_and_memory(stop: float, repeats: int, figures: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        base = [CLI, "compare", "--no-build", "--no-plots", "--stop-time", str(stop), "--presets", "paper"]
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
        print(f"5. compare (2 scenes x 3 controllers, {stop:g} s), the whole command: {wall_parallel:.2f} s on "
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
              f"speed-up of {ceiling:.2f} (each copy's CPU time grows when all cores are busy)\n")  # fmt: skip
        figures["hardware_speedup_ceiling"] = ceiling

        run = [CLI, "run", str(PY_SYSTEM), "--no-build", "--no-progress", "--force"]
        one = statistics.median(peak_memory([*run, "--stop-time", str(stop), "--out", f"{tmp}/m"])[0] for _ in range(3))
        longer = statistics.median(
            peak_memory([*run, "--stop-time", str(4 * stop), "--out", f"{tmp}/m4"])[0] for _ in range(3)
        )
        print(f"6. peak memory (RSS of the process tree): one run {one:.0f} MB ({4 * stop:g} s horizon: "
              f"{longer:.0f} MB; target <= 150 MB and flat in the horizon); compare {compare_peak:.0f} MB")  # fmt: skip
        figures |= {"peak_mb_run": one, "peak_mb_run_4x": longer, "peak_mb_compare": compare_peak}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="20 s and 200 s horizons, 3 repeats (a smoke test)")
    parser.add_argument("--only", type=int, nargs="+", choices=range(1, 7), metavar="N", help="only these sections")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    stop, long_stop = (20.0, 200.0) if args.quick else (100.0, 1000.0)
    repeats = 3 if args.quick else args.repeats
    sections = set(args.only or range(1, 7))
    subprocess.run([CLI, "build"], check=True, stdout=subprocess.DEVNULL)
    figures: dict[str, object] = {"cores": os.cpu_count(), "horizon_s": stop, "repeats": repeats}
    print(f"machine: {os.cpu_count()} cores, Python {sys.version.split()[0]}; Scene 1, DLISMC {PRESET}, h = 10 ms; "
          f"horizons {stop:g} s and {long_stop:g} s; medians over {repeats} repeats\n")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="auv_bench_") as tmp:
        if 1 in sections:
            versus_numpy(stop, long_stop, repeats, Path(tmp), figures)
        if 2 in sections:
            in_process(stop, repeats, figures)
        if 3 in sections:
            step_profile(stop, long_stop, repeats, figures)
        if 4 in sections:
            robustness_study(20 if args.quick else None, 2 if args.quick else 10, Path(tmp), figures)
    if sections & {5, 6}:  # one section of commands: the memory runs reuse the compare folder
        compare_and_memory(stop, repeats, figures)
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
