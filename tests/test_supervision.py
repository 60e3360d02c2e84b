"""Signals, crashes and hangs, each in a real `auv-cosim run` process (issue 13, cases 8, 10 and 11): what the
user sees (exit status, one line on stderr) and what the output folder holds afterwards."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hostile import hostile_system

from auv_cosim.cli import Exit
from orchestrator.results import read_results

CLI = Path(sys.executable).parent / "auv-cosim"
ROOT = Path(__file__).resolve().parent.parent


STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_leftovers():
    """A test that fails half-way leaves no command running (its simulations follow it: PR_SET_PDEATHSIG)."""
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)


def start(args: list[str], tmp: Path, **env) -> subprocess.Popen:
    """`auv-cosim ARGS` in a session of its own (as a shell starts a job: a terminal's Ctrl-C reaches its
    process group), with TMPDIR in the test's folder, so leaked extraction folders show."""
    scratch = tmp / "scratch"
    scratch.mkdir(exist_ok=True)
    proc = subprocess.Popen([str(CLI), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "TMPDIR": str(scratch), **env})  # fmt: skip
    STARTED.append(proc)
    return proc


def run_json(out: Path) -> dict:
    return json.loads((out / "run.json").read_text())


def wait_running(out: Path, proc: subprocess.Popen, rows: int = 3, timeout: float = 60) -> dict:
    """Wait until the run is under way (run.json says running and results.csv has some rows)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            info = run_json(out)
            if info["status"] == "running" and (out / "results.csv").read_text().count("\n") > rows:
                return info
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.05)
    raise AssertionError("the run did not get under way")


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


@pytest.mark.parametrize("signum,code", [(signal.SIGINT, Exit.INTERRUPTED), (signal.SIGTERM, Exit.TERMINATED)],
                         ids=["ctrl-c", "sigterm"])  # fmt: skip
def test_a_signal_to_the_process_group_ends_a_run_as_interrupted_with_every_step_saved(tmp_path, hostile, signum,
                                                                                       code):  # fmt: skip
    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    out = tmp_path / "out"
    proc = start(["run", str(system), "--out", str(out), "--no-progress"], tmp_path)  # the CSV writer process too
    wait_running(out, proc)
    os.killpg(proc.pid, signum)  # as a terminal's Ctrl-C does: to every process of the group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert f"interrupted by {signal.Signals(signum).name}" in stderr
    info = run_json(out)
    assert info["status"] == "interrupted" and info["signal"] == signal.Signals(signum).name
    assert info["error"]["type"] == "InterruptedRun" and "fmi2" not in info["error"]["message"]  # no FMU blamed
    results = read_results(out)
    assert len(results) == info["steps"] + 1  # every step run.json counts is a row of results.csv
    assert results["time"][-1] == info["time_reached"] and results["h.y"][-1] == pytest.approx(results["time"][-1])
    assert not list((tmp_path / "scratch").iterdir())  # extraction folders removed


@pytest.mark.parametrize("mode,how", [(7, "SIGSEGV"), (8, "SIGABRT"), (9, "status 1")],
                         ids=["segfault", "abort", "exit-1"])  # fmt: skip
def test_an_fmu_that_kills_its_process_in_doStep_leaves_a_crashed_run_record(tmp_path, hostile, mode, how):
    system = hostile_system(tmp_path / "h.ssd", hostile, mode=mode, trigger=0.25)
    out = tmp_path / "out"
    proc = start(["run", str(system), "--out", str(out), "--no-progress"], tmp_path)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == Exit.ERROR
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and how in lines[0] and "after t = 0.2 s" in lines[0], stderr
    info = run_json(out)
    assert info["status"] == "crashed" and info["time_reached"] == pytest.approx(0.2) and info["steps"] == 2
    assert (info["crash"].get("signal") or f"status {info['crash'].get('exit_status')}") == how
    times = list(read_results(out)["time"])  # whole rows only, those flushed before the crash (at most 0.5 s old)
    assert times == pytest.approx([0.0, 0.1, 0.2][: len(times)])
    assert not list((tmp_path / "scratch").iterdir())


def test_sigkill_of_the_simulating_process_is_recorded_as_a_crash(tmp_path, hostile):
    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    out = tmp_path / "out"
    proc = start(["run", str(system), "--out", str(out), "--no-progress", "--inline-csv"], tmp_path)
    info = wait_running(out, proc)
    assert info["pid"] != proc.pid  # the simulation runs in a child of the command
    os.kill(info["pid"], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == Exit.ERROR and "killed by SIGKILL" in stderr and len(stderr.strip().splitlines()) == 1
    info = run_json(out)
    assert info["status"] == "crashed" and info["crash"]["signal"] == "SIGKILL"
    results = read_results(out)  # every row on disk is whole, and none is past the time the run reached
    assert 0 < results["time"][-1] <= info["time_reached"] and info["crash"]["time_saved"] == results["time"][-1]
    assert not list((tmp_path / "scratch").iterdir())


def test_sigkill_of_the_command_stops_its_simulation_too(tmp_path, hostile):
    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    out = tmp_path / "out"
    proc = start(["run", str(system), "--out", str(out), "--no-progress"], tmp_path)
    info = wait_running(out, proc)
    below = descendants(proc.pid)
    assert info["pid"] in below
    proc.kill()
    proc.wait(10)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(Path(f"/proc/{p}").exists() for p in below):
        time.sleep(0.05)
    assert not [p for p in below if Path(f"/proc/{p}").exists()]  # no orphan goes on simulating
    assert run_json(out)["status"] == "interrupted"  # told by the kernel (SIGTERM), it saved what it had


@pytest.mark.parametrize("function", ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2ExitInitializationMode",
                                      "fmi2GetReal", "fmi2Terminate"])  # fmt: skip
def test_the_step_timeout_covers_every_fmi_call(tmp_path, hostile, function):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    proc = start(["run", str(system), "--out", str(out), "--no-progress", "--step-timeout", "0.5"], tmp_path,
                 HOSTILE_HANG=function)  # fmt: skip
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == Exit.STEP_TIMEOUT, stderr
    assert f"{function} did not return within the wall-clock limit of 0.5 s" in stderr and "component 'h'" in stderr
    info = run_json(out)
    assert info["status"] == "failed" and info["error"]["type"] == "StepTimeoutError"
    assert not list((tmp_path / "scratch").iterdir())


def alive(pids: list[int], wait: float = 30.0) -> list[int]:
    """Those of ``pids`` still running after up to ``wait`` seconds (processes end asynchronously)."""
    deadline = time.monotonic() + wait
    while True:
        running = _running(pids)
        if not running or time.monotonic() > deadline:
            return running
        time.sleep(0.05)


def _running(pids: list[int]) -> list[int]:
    out = []
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.append(p)
    return out


@pytest.mark.parametrize("presses", [1, 2], ids=["one-ctrl-c", "two-ctrl-c"])
def test_ctrl_c_on_compare_stops_every_worker_and_exits_130(tmp_path, fmu_paths, presses):
    out = tmp_path / "cmp"
    proc = start(["compare", "--out", str(out), "--scenes", "1", "2", "--controllers", "dlismc", "pid",
                  "--stop-time", "2000", "--jobs", "2", "--no-build", "--no-plots"], tmp_path)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        runs = list(out.glob("paper/scene*/*/results.csv"))
        if len(runs) == 2 and all(r.read_text().count("\n") > 3 for r in runs):
            break
        time.sleep(0.1)
    workers = descendants(proc.pid)
    assert len(_running(workers)) >= 2
    for _ in range(presses):
        os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == Exit.INTERRUPTED, stderr
    assert "Traceback" not in stderr and "auv-cosim compare: interrupted" in stderr
    assert not alive(workers)  # no worker outlives the command
    summary = json.loads((out / "compare.json").read_text())
    assert summary["interrupted"] and {r["status"] for r in summary["runs"]} <= {"interrupted", "not run", "completed"}
    started = [r for r in summary["runs"] if r["status"] == "interrupted"]
    assert len(started) == 2
    for run in started:  # each stopped run says so in its own run.json
        assert run_json(Path(run["task"]["out_dir"]))["status"] == "interrupted"


def test_ctrl_c_on_a_sweep_is_one_line_not_the_workers_tracebacks(tmp_path, fmu_paths):
    spec = tmp_path / "s.toml"
    spec.write_text(f"""
[study]
name = "cc"
analysis = "auv_cosim.metrics:TRACKING"
system = "{ROOT / "systems" / "pid.ssd"}"
samples = 40
seed = 1
stop_time = 20.0
metrics = ["position.iae"]
[random]
"disturbance.phase_u" = {{ distribution = "uniform", low = 0.0, high = 1.0 }}
""")
    out = tmp_path / "cc.csv"
    proc = start(["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-build"], tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out.is_file() and out.read_text().count("\n") >= 2):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    below = descendants(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C reaches the sweep and its cluster's processes
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == Exit.INTERRUPTED, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-3000:]
    assert [line for line in stdout.splitlines() if line.startswith("sweep interrupted: ")]
    assert not alive(below)


@pytest.mark.parametrize("exitcode, signals, status", [
    (130, [signal.SIGINT], "interrupted"),  # a second Ctrl-C interrupted its ending: the user's stop
    (-signal.SIGKILL, [signal.SIGINT], "interrupted"),  # killed by the supervisor after the grace time
    (-signal.SIGSEGV, [signal.SIGINT], "crashed"),  # a crash stays a crash, whatever came before it
    (130, [], "crashed"),  # no signal of the user's: nothing to say it was an interrupt
])  # fmt: skip
def test_a_child_that_ends_without_its_result_after_the_users_signal_is_interrupted_not_crashed(
    tmp_path, exitcode, signals, status
):
    """run.json says what the command says (compare.json's `interrupted`, exit 130), with how it ended."""
    import types

    from orchestrator.supervision import record_crash

    (tmp_path / "run.json").write_text(json.dumps({"status": "running", "system": "s.ssd"}))
    child = types.SimpleNamespace(exitcode=exitcode, shared=[12.0, 0.12], pid=4242, out_dir=tmp_path, record={})
    crash = record_crash(child, signals)
    record = run_json(tmp_path)
    assert record["status"] == status and record["steps"] == 12 and record["crash"] == crash
    assert (crash.get("interrupted_by") == "SIGINT") == (status == "interrupted")
    assert record["error"]["type"] == ("InterruptedRun" if status == "interrupted" else "Crashed")
