"""A cluster without a shared file system: a `dask worker` that cannot see the client's files runs a sweep
and a quick tuning, the FMUs reaching it by content (orchestrator/sweeps/content.py), once per worker.

The worker runs in a mount namespace of its own (``unshare``) in which the client's folder is covered by an
empty tmpfs, from a fresh working directory: the files exist for the client and are not there for the
worker (checked on the worker). Where the system allows no mount namespace the test is skipped.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from orchestrator.sweeps import load_study, read_rows, run_sweep  # noqa: E402
from orchestrator.sweeps.worker import cache_stats, run_sample  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
C_FMUS = ("AuvPlantC", "DisturbanceC", "ReferenceC", "PidControllerC")


def _namespace_prefix() -> list[str] | None:
    """The unshare command that gives a process its own mount namespace here (as root, or in a user
    namespace), or None."""
    for prefix in (["unshare", "--mount"], ["unshare", "--user", "--map-root-user", "--mount"]):
        try:
            probe = subprocess.run([*prefix, "sh", "-c", "mount -t tmpfs tmpfs /mnt"], capture_output=True,
                                   timeout=20)  # fmt: skip
        except (OSError, subprocess.SubprocessError):
            continue
        if probe.returncode == 0:
            return prefix
    return None


def client_tree(root: Path, fmu_paths: dict[str, Path]) -> Path:
    """The client's files: the PID closed loop on the C twins, its parameter sets, FMUs and a study."""
    (root / "systems" / "c").mkdir(parents=True)
    shutil.copy(ROOT / "systems" / "c" / "pid.ssd", root / "systems" / "c" / "pid.ssd")
    shutil.copytree(ROOT / "systems" / "c" / "parameters", root / "systems" / "c" / "parameters")
    (root / "build" / "fmus").mkdir(parents=True)
    for name in C_FMUS:
        shutil.copy(fmu_paths[name], root / "build" / "fmus" / f"{name}.fmu")
    (root / "studies").mkdir()
    return root


def _wait_for(path: Path, proc: subprocess.Popen, what: str, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not path.is_file() or not path.read_text().strip():
        if proc.poll() is not None:
            raise RuntimeError(f"{what} exited with {proc.returncode}: {proc.stderr.read().decode()[-2000:]}")
        if time.monotonic() - t0 > timeout:
            raise RuntimeError(f"{what} did not start within {timeout:g} s")
        time.sleep(0.2)


@pytest.fixture(scope="module")
def isolated(tmp_path_factory, fmu_paths, c_fmus):
    """(client, the client's folder): a scheduler and one worker process that cannot see that folder."""
    prefix = _namespace_prefix()
    if prefix is None:
        pytest.skip("no mount namespace here (unshare --mount refused): cannot hide the client's files")
    base = tmp_path_factory.mktemp("isolated")
    client_root = client_tree(base / "client", c_fmus)
    scheduler_file = base / "scheduler.json"
    worker_dir = base / "worker"
    worker_dir.mkdir()
    scheduler = subprocess.Popen(
        [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(scheduler_file)],
        cwd=base, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    worker = None
    try:
        _wait_for(scheduler_file, scheduler, "dask scheduler")
        script = ('mount -t tmpfs tmpfs "$1" && cd "$2" && exec "$3" worker --scheduler-file "$4" --nthreads 1 '
                  '--nworkers 1 --no-dashboard --local-directory "$2"')  # fmt: skip
        worker = subprocess.Popen(
            [*prefix, "sh", "-c", script, "sh", str(client_root), str(worker_dir), str(BIN / "dask"),
             str(scheduler_file)],
            cwd=base, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
        )  # fmt: skip
        address = json.loads(scheduler_file.read_text())["address"]
        client = distributed.Client(address, timeout="30s")
        try:
            client.wait_for_workers(1, timeout=60)
            yield client, client_root
        finally:
            client.close()
    finally:
        for proc in (worker, scheduler):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def test_the_worker_cannot_see_the_clients_files(isolated):
    client, root = isolated
    fmu = root / "build" / "fmus" / "PidControllerC.fmu"
    assert fmu.is_file()  # for the client
    # Functions of the standard library only: the worker has the installed package, not this test module.
    assert list(client.run(os.path.exists, str(fmu)).values()) == [False]
    assert list(client.run(os.path.isdir, str(root)).values()) == [True]  # the empty tmpfs over it
    assert list(client.run(os.listdir, str(root)).values()) == [[]]
    for cwd in client.run(os.getcwd).values():
        assert not Path(cwd).is_relative_to(root)


def test_a_sweep_runs_on_a_worker_without_the_files_each_fmu_shipped_once(isolated, tmp_path):
    client, root = isolated
    study_path = root / "studies" / "remote.toml"
    study_path.write_text(
        textwrap.dedent("""
        [study]
        name = "remote"
        analysis = "auv_cosim.metrics:TRACKING"
        samples = 3
        seed = 5
        stop_time = 2.0
        step = 0.01
        metrics = ["position.iae", "phi.rmse"]

        [fixed]
        parameter_sets = ["../systems/c/parameters/scene1.ssv"]

        [[cases]]
        name = "PID"
        system = "../systems/c/pid.ssd"
        preset = "paper"

        [random]
        "disturbance.phase_u" = { distribution = "uniform", low = 0.0, high = 6.283185307179586 }
        """)
    )
    study = load_study(study_path)
    before = client.run(cache_stats)
    summary = run_sweep(study, tmp_path / "remote.csv", client=client, progress=False, log=None)
    assert summary.finished and summary.completed == 3, summary
    _, rows = read_rows(tmp_path / "remote.csv")
    # The same numbers as the sample run here, in the client's process, from the client's own files.
    for row in rows:
        local = run_sample(study.task(study.sample(row["sample"])))
        assert local["status"] == "completed"
        assert row["position.iae"] == local["position.iae"]
        assert row["phi.rmse"] == local["phi.rmse"]
    after = client.run(cache_stats)
    for address, stats in after.items():
        fetched = stats["content_fetched"] - before[address]["content_fetched"]
        assert fetched in (0, len(C_FMUS)), stats  # each FMU at most once, whatever the number of tasks
    assert sum(s["content_fetched"] for s in after.values()) >= len(C_FMUS)
    # A second sweep on the same worker fetches nothing again.
    again = run_sweep(study, tmp_path / "again.csv", client=client, progress=False, log=None)
    assert again.completed == 3
    assert client.run(cache_stats) and all(
        s["content_fetched"] == after[a]["content_fetched"] for a, s in client.run(cache_stats).items()
    )


def test_a_quick_tuning_runs_on_a_worker_without_the_files(isolated, tmp_path):
    from test_tune import tuning_file

    from auv_cosim.metrics import TRACKING
    from orchestrator.sweeps.optimise import load_tuning, run_tuning

    client, root = isolated
    path = tuning_file(root, "remote-tune", population=5, generations=1, stop_time=3.0)
    tuning = load_tuning(path, analysis=TRACKING)
    summary = run_tuning(tuning, tmp_path / "tune", client=client, progress=False, log=None)
    (result,) = summary.cases
    assert result.evaluations == result.ran == 10
    _, rows = read_rows(tmp_path / "tune" / "PID.csv")
    assert all(r["status"] == "completed" for r in rows) and result.cost == min(r["cost"] for r in rows)
    hosts, pids = client.run(socket.gethostname), client.run(os.getpid)
    assert {r["worker"] for r in rows} == {f"{hosts[a]}:{pids[a]}" for a in hosts}  # the isolated worker ran them
