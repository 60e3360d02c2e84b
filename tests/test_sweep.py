"""Sweeps on a real Dask LocalCluster of two worker processes: rows, failures, a killed worker, resume."""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from auv_cosim.cli import main  # noqa: E402
from auv_cosim.metrics import flatten, run_metrics  # noqa: E402
from orchestrator.execution import simulate  # noqa: E402
from orchestrator.sweeps import load_study, local_cluster, read_rows, run_sweep  # noqa: E402
from orchestrator.sweeps.worker import cache_stats  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"


def study_file(tmp_path: Path, systems: Path, samples: int, stop_time: float = 1.0, grid: str = "",
               name: str = "s") -> Path:  # fmt: skip
    path = tmp_path / f"{name}.toml"
    path.write_text(
        textwrap.dedent(f"""
        [study]
        name = "{name}"
        analysis = "auv_cosim.metrics:TRACKING"
        system = "{systems / "dlismc.ssd"}"
        preset = "tuned"
        samples = {samples}
        seed = 11
        stop_time = {stop_time}
        step = 0.01
        metrics = ["position.iae", "position.rmse", "phi.rmse", "tau_u.saturated_fraction"]

        [grid]
        {grid}

        [random]
        "disturbance.phase_u" = {{ distribution = "uniform", low = 0.0, high = 6.283185307179586 }}
        "disturbance.amplitude_u" = {{ distribution = "uniform", low = 0.5, high = 1.5, relative = true }}
        """)
    )
    return path


@pytest.fixture(scope="session")
def systems(tmp_path_factory, fmu_paths) -> Path:
    """A private copy of systems/ and build/fmus: other work rebuilding the FMUs meanwhile cannot touch it."""
    root = tmp_path_factory.mktemp("snapshot")
    shutil.copytree(SYSTEMS, root / "systems")
    shutil.copytree(ROOT / "build" / "fmus", root / "build" / "fmus")
    return root / "systems"


@pytest.fixture(scope="module")
def client(systems):
    cluster = local_cluster(2, quiet=True)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_small_sweep_on_two_workers_gives_one_row_per_sample_and_extracts_each_fmu_once_per_worker(
    tmp_path, systems, client
):
    study = load_study(study_file(tmp_path, systems, samples=4, grid='"controller.alpha2_x" = [0.2, 0.3]'))
    before = client.run(cache_stats)
    summary = run_sweep(study, tmp_path / "r.csv", client=client, progress=False, log=None)
    assert summary.finished and summary.completed == summary.ran == 8 and summary.workers == 2
    meta, rows = read_rows(tmp_path / "r.csv")
    assert [r["sample"] for r in rows] == list(range(8))
    for row in rows:
        sample = study.sample(row["sample"])
        assert row["status"] == "completed" and row["error"] is None and row["key"] == sample.key
        assert all(row[name] == value for name, value in sample.inputs.items())
        assert all(math.isfinite(row[m]) for m in study.metrics)
    # The sweep's numbers are those of a direct run with the same parameters
    task = study.task(study.sample(5))
    direct = flatten(run_metrics(simulate(systems / "dlismc.ssd", stop_time=1.0, step_size=0.01,
                                          parameters={n: v.value for n, v in task.overrides.items()})))  # fmt: skip
    assert rows[5]["position.iae"] == direct["position.iae"] and rows[5]["phi.rmse"] == direct["phi.rmse"]
    # Each worker that ran samples (which ones did is Dask's choice) checked and extracted each of the system's
    # four FMUs once for all its tasks
    after = client.run(cache_stats)
    assert sum(after[w]["tasks"] - before[w]["tasks"] for w in after) == 8
    ran = [stats for stats in after.values() if stats["tasks"] > 0]
    assert ran and {r["worker"].rsplit(":", 1)[1] for r in rows} <= {str(stats["pid"]) for stats in ran}
    for stats in ran:  # 8 tasks, 4 extractions per worker that ran any: loaded per worker, not per task
        assert stats["extractions"] == 4
        assert sorted(a.split(".fmu@")[0] for a in stats["archives"]) == [
            "AuvPlant", "Disturbance", "DlismcController", "Reference"]  # fmt: skip
    assert meta["sessions"][-1]["completed"] == 8


def test_a_failing_sample_is_recorded_with_its_error_and_the_sweep_goes_on(tmp_path, systems, client):
    # m0 = -1 is rejected by the plant FMU; a 1e9 N surge force makes the explicit integration blow up
    grid = '"plant.m0" = [-1.0, 215.0]\n"disturbance.bias_u" = [0.0, 1e9]'
    study = load_study(study_file(tmp_path, systems, samples=1, stop_time=2.0, grid=grid))
    summary = run_sweep(study, tmp_path / "r.parquet", client=client, progress=False, log=None)
    assert summary.finished and (summary.completed, summary.failed) == (1, 3)
    _, rows = read_rows(tmp_path / "r.parquet")
    by_point = {(r["plant.m0"], r["disturbance.bias_u"]): r for r in rows}
    assert len(rows) == 4 and len(by_point) == 4
    for bias in (0.0, 1e9):
        rejected = by_point[(-1.0, bias)]
        assert rejected["status"] == "failed" and "m0 = -1.0 must be > 0" in rejected["error"]
        assert "component 'plant'" in rejected["error"] and rejected["position.iae"] is None
    diverged = by_point[(215.0, 1e9)]
    assert diverged["status"] == "failed" and "the run diverged" in diverged["error"] and "t = " in diverged["error"]
    assert diverged["phi.rmse"] is None
    assert by_point[(215.0, 0.0)]["status"] == "completed" and by_point[(215.0, 0.0)]["position.iae"] > 0


def test_a_killed_worker_s_tasks_rerun_on_the_other_workers(tmp_path, systems):
    study = load_study(study_file(tmp_path, systems, samples=16, stop_time=3.0))
    killed: dict = {}
    cluster = local_cluster(2, quiet=True)
    c = distributed.Client(cluster)
    try:
        pids = c.run(os.getpid)

        def kill_a_busy_worker(row):
            if killed:
                return
            processing = c.processing()
            victim = next(w for w in sorted(processing, key=lambda w: -len(processing[w])) if w in pids)
            killed.update(pid=pids[victim], keys=set(processing[victim]))
            os.kill(pids[victim], signal.SIGKILL)

        summary = run_sweep(study, tmp_path / "r.csv", client=c, progress=False, log=None, on_row=kill_a_busy_worker)
    finally:
        c.close()
        cluster.close()
    assert killed["keys"], "the killed worker had no task: the test proved nothing"
    _, rows = read_rows(tmp_path / "r.csv")
    assert sorted(r["sample"] for r in rows) == list(range(16))  # every sample exactly once
    assert all(r["status"] == "completed" for r in rows) and summary.finished and summary.lost == 0
    prefix = f"auv-cosim-{study.name}-"
    lost = [r for r in rows if any(k.startswith(f"{prefix}{r['sample']}-{r['key']}-") for k in killed["keys"])]
    assert len(lost) == len(killed["keys"])
    # Rerun by another worker (one the victim finished in the instant before the kill may keep its pid)
    assert any(not r["worker"].endswith(f":{killed['pid']}") for r in lost)


def test_an_interrupted_sweep_keeps_what_finished_and_resume_runs_only_the_rest(tmp_path, systems, client):
    study = load_study(study_file(tmp_path, systems, samples=10))
    out = tmp_path / "r.csv"

    def interrupt_after_three(row):
        if len(seen) == 3:
            raise KeyboardInterrupt
        seen.append(row["sample"])

    seen: list[int] = []
    first = run_sweep(study, out, client=client, progress=False, log=None, on_row=interrupt_after_three)
    assert first.interrupted and not first.finished
    _, rows = read_rows(out)
    done = {r["sample"]: r for r in rows}
    assert len(done) == 4 and set(seen) < set(done)  # the fourth row was written before the hook interrupted

    resumed: list[int] = []
    second = run_sweep(study, out, client=client, progress=False, log=None, resume=True,
                       on_row=lambda r: resumed.append(r["sample"]))  # fmt: skip
    assert second.finished and second.skipped == 4 and sorted(resumed) == sorted(set(range(10)) - set(done))
    _, rows = read_rows(out)
    assert [r["sample"] for r in rows] == list(range(10))
    for row in rows:  # what was done before was kept as it was, not run again
        if row["sample"] in done:
            assert row == done[row["sample"]]


def test_resume_after_the_sweep_process_is_killed(tmp_path, systems, client):
    spec = study_file(tmp_path, systems, samples=24, stop_time=3.0)
    out = tmp_path / "r.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "auv_cosim.cli", "sweep", str(spec), "--out", str(out), "--workers", "2",
         "--no-build", "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if out.is_file() and out.read_text().count("\n") >= 1 + 4:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its cluster's processes, all at once, mid-write
        proc.wait(10)
    _, rows = read_rows(out)
    done = {r["sample"]: r for r in rows}
    assert 4 <= len(done) < 24

    study = load_study(spec)
    resumed: list[int] = []
    summary = run_sweep(study, out, client=client, progress=False, log=None, resume=True,
                        on_row=lambda r: resumed.append(r["sample"]))  # fmt: skip
    assert summary.finished and summary.skipped == len(done)
    assert sorted(resumed) == sorted(set(range(24)) - set(done))  # only the missing samples ran
    _, rows = read_rows(out)
    assert [r["sample"] for r in rows] == list(range(24))
    assert all(r == done[r["sample"]] for r in rows if r["sample"] in done)


def test_a_sweep_on_its_own_local_cluster_ends_without_warnings(tmp_path, systems):
    """Closing the local cluster removes workers that hold the FMUs published by content; the scheduler's
    warnings that this "lost computed tasks" (true of none by then) must not reach the user."""
    spec = study_file(tmp_path, systems, samples=2, stop_time=0.5)
    proc = subprocess.run(
        [sys.executable, "-m", "auv_cosim.cli", "sweep", str(spec), "--out", str(tmp_path / "r.csv"), "--workers",
         "2", "--no-build", "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "sweep finished" in proc.stdout
    assert "warning" not in proc.stderr.lower(), proc.stderr


def test_cli_sweep_on_an_existing_scheduler_then_sweep_plot(tmp_path, systems, client, capsys):
    spec = study_file(tmp_path, systems, samples=3, grid='"controller.alpha2_x" = [0.2, 0.3]', name="cli")
    out = tmp_path / "cli.csv"
    args = ["sweep", str(spec), "--scheduler", client.scheduler.address, "--out", str(out), "--no-build",
            "--no-progress", "--plot"]  # fmt: skip
    assert client.scheduler.address.startswith("tls://")
    assert main(args) == 1  # no credentials for the cluster: refused, in one line
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob("cli.study.json"))  # and it left no empty results
    sec = client.cluster.security  # the credentials, as a user gives them in Dask's configuration (docs/SWEEPS.md)
    with tls_credentials(sec):
        run_cli_sweep_then_plot(args, tmp_path, out, capsys)


@contextmanager
def tls_credentials(sec):
    import dask

    with dask.config.set({"distributed.comm.tls.ca-file": sec.tls_ca_file,
                          "distributed.comm.tls.client.cert": sec.tls_client_cert,
                          "distributed.comm.tls.client.key": sec.tls_client_key}):  # fmt: skip
        yield


INTRUDER = """
import asyncio, sys
from distributed.comm import connect
from distributed.security import Security

async def attempt(address, **kw):
    comm = await asyncio.wait_for(connect(address, timeout=5, **kw), 10)
    await asyncio.wait_for(comm.write({"op": "identity"}), 10)
    return await asyncio.wait_for(comm.read(), 10)

address = sys.argv[1]
for label, addr, kw in [("no certificate", address, {}),
                        ("another CA", address, Security.temporary().get_connection_args("client")),
                        ("plain tcp", address.replace("tls://", "tcp://"), {})]:
    try:
        asyncio.run(attempt(addr, **kw))
        print(label, "CONNECTED")
    except BaseException as exc:
        print(label, "refused", type(exc).__name__)
"""


def test_the_local_cluster_refuses_a_client_without_its_credentials(client):
    proc = subprocess.run([sys.executable, "-c", INTRUDER, client.scheduler.address], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 3 and all(" refused " in line for line in lines), proc.stdout + proc.stderr
    assert client.submit(sum, [1, 2]).result() == 3  # while the sweep's own client works


def run_cli_sweep_then_plot(args, tmp_path, out, capsys):
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "6 samples (1 case(s) x 2 grid point(s) x 3 draw(s)); 0 already done, 6 to run on 2 worker(s)" in text
    png, md = tmp_path / "cli_boxplots.png", tmp_path / "cli_summary.md"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    _, rows = read_rows(out)
    for point, value in enumerate((0.2, 0.3)):  # one box and one row per grid point, not pooled
        iae = np.array([r["position.iae"] for r in rows if r["point"] == point])
        assert f"| position.iae | dlismc_tuned, controller.alpha2_x={value:g} | 3 | 3 | {np.median(iae):.4g} |" in (
            md.read_text()
        )
    assert main(args[:-1]) == 1  # the results exist: --resume or --force
    assert "--resume to go on from them" in capsys.readouterr().err
    assert main([*args[:-1], "--resume"]) == 0
    assert "6 already done, 0 to run" in capsys.readouterr().out
    assert main(["sweep-plot", str(out), "--out", str(tmp_path / "figs"), "--metrics", "phi.rmse"]) == 0
    assert (tmp_path / "figs" / "cli_boxplots.png").is_file()
    assert "| phi.rmse | dlismc_tuned, controller.alpha2_x=0.3 | 3 | 3 |" in capsys.readouterr().out


def test_only_the_harmless_cancel_race_of_distributed_sync_is_kept_from_the_user():
    """A Ctrl-C before distributed's sync() started its call makes sync's `cancel` callback raise NameError
    (its `future` is not assigned yet), which tornado logs with a traceback; that record, and only that one,
    is dropped (it once ended `sweep` Ctrl-C with a traceback)."""
    import logging
    import os
    import sys

    from orchestrator.sweeps.runner import _SYNC_CANCEL_RACE

    def record_of(filename: str, name: str) -> logging.LogRecord:
        scope: dict = {}
        exec(compile(f"def {name}():\n    return future  # noqa: F821\n", filename, "exec"), scope)
        try:
            scope[name]()
        except NameError:
            info = sys.exc_info()
        return logging.LogRecord("tornado.application", logging.ERROR, filename, 1, "Exception in callback",
                                 None, info)  # fmt: skip

    race = record_of(os.path.join("site-packages", "distributed", "utils.py"), "cancel")
    assert not _SYNC_CANCEL_RACE.filter(race)
    assert _SYNC_CANCEL_RACE.filter(record_of(os.path.join("site-packages", "ours.py"), "cancel"))
    assert _SYNC_CANCEL_RACE.filter(record_of(os.path.join("site-packages", "distributed", "utils.py"), "other"))
    plain = logging.LogRecord("tornado.application", logging.ERROR, "x", 1, "something else", None, None)
    assert _SYNC_CANCEL_RACE.filter(plain)
