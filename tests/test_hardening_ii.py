"""Issue 23 (hardening II): a machine shared with another local user, FMUs that misbehave as processes, no
hang, no traceback. One test (or more) per numbered case; docs/DECISIONS.md "Guarantees" says what holds.

The other local user is ``nobody``, reached with ``setpriv`` (the tests run as root on our machines); where
no second uid can be had those tests are skipped, saying why."""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import pwd
import py_compile
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import pytest
from hostile import HOSTILE_MD, hostile_system, rewrite

from orchestrator import fmu_cache
from orchestrator.errors import CosimError, FmuLoadError
from orchestrator.fmu import FmuArchive

CLI = Path(sys.executable).parent / "auv-cosim"
ROOT = Path(__file__).resolve().parent.parent


def _second_uid() -> str | None:
    """Why no second uid can be had here (None: ``nobody`` through ``setpriv``)."""
    if os.name != "posix" or os.geteuid() != 0:
        return "the tests do not run as root: they cannot act as another user"
    if shutil.which("setpriv") is None:
        return "no setpriv on this machine"
    try:
        pwd.getpwnam("nobody")
    except KeyError:
        return "no user 'nobody' on this machine"
    return None


needs_second_uid = pytest.mark.skipif(_second_uid() is not None, reason=f"needs a second uid: {_second_uid()}")


def as_nobody(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(["setpriv", "--reuid", "nobody", "--regid", "nogroup", "--clear-groups", *cmd],
                          check=True, capture_output=True, text=True, timeout=60)  # fmt: skip


def cli(*args: str, env: dict | None = None, timeout: float = 180, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, **kw)  # fmt: skip


def one_line(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.fixture
def shared():
    """A sticky folder open to everyone (as ``/tmp`` is), that both users reach: pytest's own temporary
    folders are closed to other users."""
    folder = Path(tempfile.mkdtemp(prefix="auvcosim_shared_", dir="/tmp"))
    os.chmod(folder, 0o1777)
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def tree_size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) if folder.exists() else 0


# ------------------------------------------------------------------------------ 1. Dask's scratch folder
SWEEP = """
[study]
name = "s"
analysis = "auv_cosim.metrics:TRACKING"
system = "{system}"
preset = "tuned"
samples = 2
seed = 1
stop_time = 0.2
step = 0.01
metrics = ["position.iae"]

[random]
"disturbance.phase_u" = {{ distribution = "uniform", low = 0.0, high = 1.0 }}
"""


@needs_second_uid
def test_the_local_clusters_workers_never_use_a_scratch_folder_another_user_made(tmp_path, shared, fmu_paths):
    """Case 1: another user makes Dask's fixed ``dask-scratch-space`` first, open to all; the sweep (cache off,
    the case where an FMU is extracted into the workers' folder) puts nothing in it and completes."""
    takeover = shared / "dask-scratch-space"
    as_nobody("mkdir", str(takeover))
    as_nobody("chmod", "0777", str(takeover))
    study = tmp_path / "s.toml"
    study.write_text(SWEEP.format(system=ROOT / "systems" / "dlismc.ssd"))
    out = tmp_path / "r.csv"
    proc = cli("sweep", str(study), "--out", str(out), "--workers", "1", "--no-build", "--no-progress",
               env={"TMPDIR": str(shared), "AUV_COSIM_FMU_CACHE": "off"}, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(takeover)) == []  # no worker folder, no extraction in the other user's folder
    assert out.read_text().count(",completed,") == 2
    assert not [p for p in shared.iterdir() if p.name.startswith("auvcosim_")]  # the private scratch removed


@needs_second_uid
def test_an_fmu_is_never_extracted_into_a_folder_another_user_can_swap(shared, hostile):
    """Case 1: the extraction folder of a load, with the cache off, sits in folders no other user can
    change between extraction and load (the same for their parents): else the load is refused."""
    theirs = shared / "theirs"
    as_nobody("mkdir", "-m", "0755", str(theirs))
    with pytest.raises(FmuLoadError, match="belongs to another user"):
        FmuArchive(hostile, cache=False, workdir=theirs)
    assert os.listdir(theirs) == []
    mine = shared / "mine"
    mine.mkdir(mode=0o700)
    FmuArchive(hostile, cache=False, workdir=mine).close()  # a folder of this user's: used
    assert os.listdir(mine) == []


# ------------------------------------------------------------------------------ 2. the cache's parent
@needs_second_uid
def test_a_cache_in_a_folder_another_user_can_change_is_not_used(tmp_path, shared, hostile):
    """Case 2: whoever can write the cache's parent can swap the cache for a link during a run; such a cache
    is not used (the run extracts privately, as with the cache off) and nothing is created in it."""
    theirs = shared / "theirs"
    as_nobody("mkdir", "-m", "0755", str(theirs))
    cache = theirs / "cache"
    system = hostile_system(tmp_path / "h.ssd", hostile)
    proc = cli("run", str(system), "-o", str(tmp_path / "out"), "--no-progress", "-vv",
               env={fmu_cache.ENV: str(cache)})  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not cache.exists() or os.listdir(cache) == []
    assert "no FMU cache" in proc.stderr and "belongs to another user" in proc.stderr
    os.chmod(theirs, 0o777)  # the same for a folder open to everyone (no sticky bit) above the cache
    group = tmp_path / "open"
    group.mkdir()
    os.chmod(group, 0o777)
    proc = cli("run", str(system), "-o", str(tmp_path / "out2"), "--no-progress", "-vv",
               env={fmu_cache.ENV: str(group / "cache")})  # fmt: skip
    assert proc.returncode == 0 and "writable by group or others" in proc.stderr
    assert not (group / "cache").exists() or os.listdir(group / "cache") == []


# ------------------------------------------------------------------------------ 3. a planted .pyc
def test_a_pyc_planted_in_a_cached_python_fmu_never_runs(tmp_path, blocks, monkeypatch):
    """Case 3: bytecode that the cache did not compile itself is refused like any changed file: the entry
    is extracted again and the FMU's own modules run."""
    cache = tmp_path / "cache"
    monkeypatch.setenv(fmu_cache.ENV, str(cache))
    path = blocks["MasterTestIntegrator"]
    code = ("import sys; from orchestrator.fmu import FmuArchive, open_instance; a = FmuArchive(sys.argv[1]); "
            "i = open_instance(a, 'x'); i.free(); print(a.unzip_dir)")  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")}
    run = [sys.executable, "-c", code, str(path)]
    entry = Path(subprocess.run(run, env=env, check=True, capture_output=True, text=True).stdout.split()[-1])
    source = entry / "resources" / "mastertest_integrator_fmu.py"
    assert source.is_file()
    marker = tmp_path / "planted_code_ran"
    evil = tmp_path / "evil.py"
    evil.write_text(f"open({str(marker)!r}, 'w').write('ran')\nraise SystemExit(99)\n")
    target = Path(importlib.util.cache_from_source(str(source)))
    target.parent.mkdir(exist_ok=True)
    # An unchecked-hash .pyc: Python loads it whatever the source says
    py_compile.compile(str(evil), cfile=str(target), invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
    again = subprocess.run(run, env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert not marker.exists()
    assert b"open(" not in target.read_bytes()  # the entry was extracted and compiled again
    assert "does not match its archive" in again.stderr


# ------------------------------------------------------------------------------ 4. refused archives
def test_an_archive_refused_for_its_model_description_leaves_nothing_in_the_cache(tmp_path, hostile, monkeypatch):
    """Case 4: the model description is read and checked in the archive, before anything is extracted."""
    cache = tmp_path / "cache"
    monkeypatch.setenv(fmu_cache.ENV, str(cache))
    payload = {f"resources/data_{k:03d}.bin": os.urandom(1 << 20) for k in range(4)}  # incompressible
    bad_mds = {
        "no_cs.fmu": re.sub(r"<CoSimulation[^>]*/>", '<ModelExchange modelIdentifier="Hostile"/>', HOSTILE_MD),
        "version.fmu": HOSTILE_MD.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'),
        "identifier.fmu": HOSTILE_MD.replace('modelIdentifier="Hostile"', 'modelIdentifier="Other"'),
        "invalid.fmu": HOSTILE_MD.replace("<ModelVariables>", "<ModelVariables><Nonsense/>"),
    }  # fmt: skip
    for name, md in bad_mds.items():
        fmu = rewrite(hostile, tmp_path / name, replace={"modelDescription.xml": md.encode()}, add=payload)
        with pytest.raises(FmuLoadError):
            FmuArchive(fmu)
    assert not cache.exists() or list(cache.iterdir()) == []


def test_many_entries_just_under_the_ratio_bound_are_refused_before_extraction(tmp_path, hostile, monkeypatch):
    """Case 4: entries of zeros each just under the 1 MiB bound of the per-entry ratio check: the archive's
    total ratio is checked too, whatever the entry sizes."""
    cache = tmp_path / "cache"
    monkeypatch.setenv(fmu_cache.ENV, str(cache))
    bomb = tmp_path / "bomb.fmu"
    shutil.copy(hostile, bomb)
    with zipfile.ZipFile(bomb, "a", zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
        for k in range(40):
            zf.writestr(f"resources/zeros_{k:03d}.bin", b"\0" * ((1 << 20) - 1))
    assert bomb.stat().st_size < 200_000
    for _ in range(3):
        with pytest.raises(FmuLoadError, match="compression ratio"):
            FmuArchive(bomb)
    assert not cache.exists() or list(cache.iterdir()) == []


# ------------------------------------------------------------------ 5-8. FMUs that misbehave as processes
def acting(act: str) -> dict[str, str]:
    """The environment that makes tests/test_fmus/hostile.c do ``act`` to its process in fmi2Instantiate."""
    return {"HOSTILE_ACT": act}


def test_an_fmu_that_changes_the_working_folder_does_not_move_the_results(tmp_path, hostile):
    """Case 5: relative -o, and the default results/<system>, are made absolute before any FMU loads."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for out in (["-o", "rel/out"], []):
        proc = cli("run", "h.ssd", *out, "--no-progress", env=acting(f"chdir:{elsewhere}"), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        folder = tmp_path / (out[1] if out else f"results/{system.stem}")
        assert {p.name for p in folder.iterdir()} >= {"results.csv", "run.json", "fmu.log"}
        assert json.loads((folder / "run.json").read_text())["status"] == "completed"
        assert str(folder) in proc.stdout
    assert list(elsewhere.iterdir()) == []


@pytest.mark.parametrize("timeout", [[], ["--step-timeout", "5"]])
def test_a_simulating_process_that_stops_ends_the_run_failed_instead_of_hanging(tmp_path, hostile, timeout):
    """Case 6: a child stopped by SIGSTOP would wait for ever: the parent notices, kills it, and the run is
    failed with the reason, in one line."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    t0 = time.monotonic()
    proc = cli("run", str(system), "-o", str(out), "--no-progress", *timeout, env=acting("stop"), timeout=60)
    assert time.monotonic() - t0 < 30
    assert proc.returncode == 1 and "stopped by SIGSTOP" in one_line(proc)
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed" and "stopped by SIGSTOP" in record["error"]["message"]


def test_the_simulating_process_neither_reads_the_terminal_nor_stops_on_writing_to_it(tmp_path, hostile):
    """Case 6: its standard input is /dev/null (an FMU that reads it gets end-of-file at once, even when the
    command's own input is a pipe that never ends), and SIGTTOU (`stty tostop`) does not stop it."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    reader = subprocess.Popen([str(CLI), "run", str(system), "-o", str(tmp_path / "a"), "--no-progress"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, **acting("stdin")})  # fmt: skip
    try:
        _, err = reader.communicate(timeout=60)  # the pipe stays open until the command ends
    finally:
        reader.kill()
    assert reader.returncode == 0, err
    proc = cli("run", str(system), "-o", str(tmp_path / "b"), "--no-progress", env=acting("ttou"), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "b" / "run.json").read_text())["status"] == "completed"


def test_a_helper_forked_by_an_fmu_neither_holds_the_command_nor_outlives_it(tmp_path, hostile):
    """Case 7: the helper keeps every inherited descriptor (the pipes to the parent among them) and sleeps
    30 s; the command ends when its simulation ends, and the helper with it."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    t0 = time.monotonic()
    proc = cli("run", str(system), "-o", str(tmp_path / "out"), "--no-progress", env=acting("fork"), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - t0 < 15
    assert "completed" in proc.stdout
    helpers = subprocess.run(["pgrep", "-f", str(system)], capture_output=True, text=True).stdout.split()
    assert helpers == []  # the helper (a fork of the simulating process, same command line) was ended


def test_an_fmu_that_closes_every_descriptor_gives_a_status_and_exit_code_that_agree(tmp_path, hostile):
    """Case 8: the pipe of the child's summary is gone; the parent reads the final status from run.json and
    says it in one line, with the exit code that goes with it."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    proc = cli("run", str(system), "-o", str(out), "--no-progress", env=acting("closefds"), timeout=60)
    record = json.loads((out / "run.json").read_text())
    assert "Traceback" not in proc.stderr and proc.stderr.strip() == "", proc.stderr
    assert record["status"] == "completed" and proc.returncode == 0
    assert len(proc.stdout.strip().splitlines()) == 1 and "completed: 10 steps" in proc.stdout
    assert len((out / "results.csv").read_text().splitlines()) == 12  # the header and 11 rows


# ------------------------------------------------------------------ 9. .ssp references outside itself
@pytest.mark.parametrize("where", ["absolute", "parent", "missing"])
def test_an_ssp_that_names_a_file_outside_itself_is_refused_before_it_is_read(tmp_path, hostile, where):
    """Case 9: the check that an .ssp is self-contained comes before anything it names is opened: the
    outside file's content never reaches the message, and "exists" and "does not" read alike."""
    from orchestrator.ssp import write_ssd

    secret = tmp_path / "secret.ssv"
    secret.write_text("TOPSECRET-api-key-12345")
    source = {"absolute": str(secret), "parent": "../secret.ssv", "missing": "../nothing_here.ssv"}[where]
    folder = tmp_path / "ssp"
    (folder / "resources").mkdir(parents=True)
    shutil.copy(hostile, folder / "resources" / "Hostile.fmu")
    write_ssd(folder / "SystemStructure.ssd", "outside", {"h": "resources/Hostile.fmu"}, [],
              parameter_sources={"h": [source]}, stop_time=1.0, step_size=0.1)  # fmt: skip
    archive = tmp_path / "outside.ssp"
    with zipfile.ZipFile(archive, "w") as zf:
        for path in sorted(folder.rglob("*")):
            zf.write(path, path.relative_to(folder).as_posix())
    proc = cli("run", str(archive), "-o", str(tmp_path / "out"), "--no-progress", "--no-build")
    line = one_line(proc)
    assert proc.returncode == 1 and f"{source!r} lies outside the archive outside.ssp" in line
    assert "TOPSECRET" not in line and "not found" not in line and "malformed" not in line
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ 13. failed runs and their folders
@pytest.mark.parametrize("arguments,says", [
    (["--set", "h.nope=1"], "has no variable 'nope' to set"),
    (["--set", "h.mode=abc"], "a String value cannot set the Integer variable 'mode'"),
    (["--record", "h.nope"], "match no variable: h.nope"),
    (["-p", "missing.ssv"], "not found"),
    (["missing FMU"], "FMU file not found"),
])  # fmt: skip
def test_arguments_the_fmus_refuse_are_checked_before_the_output_folder_is_made(tmp_path, hostile, arguments, says):
    """Case 13: what can be checked against the FMUs' model descriptions is checked before the folder is
    made; the corrected command into the same folder then runs."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    if arguments == ["missing FMU"]:
        broken = tmp_path / "m.ssd"
        broken.write_text(system.read_text().replace(str(hostile), str(tmp_path / "Missing.fmu")))
        proc = cli("run", str(broken), "-o", str(tmp_path / "out"), "--no-progress", "--no-build")
    else:
        proc = cli("run", str(system), "-o", str(tmp_path / "out"), "--no-progress", *arguments, cwd=tmp_path)
    assert proc.returncode == 1 and says in one_line(proc)
    assert not (tmp_path / "out").exists()


def test_a_folder_holding_only_the_record_of_a_run_that_failed_at_its_start_does_not_block_the_next(tmp_path, hostile):
    """Case 13: a run that fails in an FMU before its first step leaves its record; the corrected command
    into the same folder is not refused (nothing computed is replaced). A run with rows still needs --force."""
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    failed = cli("run", str(system), "-o", str(out), "--no-progress", "--set", "h.mode=11")
    assert failed.returncode == 1
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed" and record["steps"] == 0
    proc = cli("run", str(system), "-o", str(out), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "completed"
    again = cli("run", str(system), "-o", str(out), "--no-progress")
    assert again.returncode == 1 and "holds the results of another run" in one_line(again)


# ------------------------------------------------------------------ 10. --scheduler that is not one
@pytest.fixture
def fake_scheduler():
    """Servers on loopback that are not Dask schedulers: ``silent`` accepts and never answers, ``garbage``
    answers bytes that are not Dask's protocol."""
    import socket
    import threading

    servers, held = [], []

    def serve(kind: str) -> str:
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        s.listen(16)
        servers.append(s)

        def loop() -> None:
            while True:
                try:
                    c, _ = s.accept()
                except OSError:
                    return
                held.append(c)
                if kind == "garbage":
                    with contextlib.suppress(OSError):
                        c.sendall(b"\xff" * 64 + b"garbage" * 100)

        threading.Thread(target=loop, daemon=True).start()
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"

    yield serve
    for s in servers + held:
        s.close()


@pytest.mark.parametrize("kind,says", [
    ("silent", "did not answer within 10 s"), ("garbage", "did not answer as a Dask scheduler does"),
    ("http", "starts with tls:// or tcp://"),
])  # fmt: skip
def test_a_scheduler_address_that_is_not_a_dask_scheduler_is_one_line_and_leaves_no_results(
    tmp_path, fake_scheduler, kind, says
):
    """Case 10: a connect timeout (stated in --help), one line each, no empty results file left."""
    address = "http://127.0.0.1:9" if kind == "http" else fake_scheduler(kind)
    out = tmp_path / "r.csv"
    t0 = time.monotonic()
    proc = cli("sweep", str(ROOT / "studies" / "robustness.toml"), "--scheduler", address, "-o", str(out),
               "--no-build", "--no-progress", timeout=90)  # fmt: skip
    assert time.monotonic() - t0 < 60
    assert proc.returncode == 1 and says in one_line(proc)
    assert not out.exists() and not list(tmp_path.iterdir())
    if kind == "silent":
        proc = cli("tune", str(ROOT / "studies" / "tune.toml"), "--scheduler", address, "-o", str(tmp_path / "t"),
                   "--no-build", "--no-progress", timeout=90)  # fmt: skip
        assert proc.returncode == 1 and says in one_line(proc)
    assert "must answer within 10 s" in " ".join(cli("sweep", "--help").stdout.split())


# ------------------------------------------------------------------ 11. --workers
@pytest.mark.parametrize("value", ["-3", "0", "two"])
def test_a_number_of_workers_below_one_is_refused(tmp_path, value):
    proc = cli("sweep", str(ROOT / "studies" / "robustness.toml"), f"--workers={value}", "--no-build",
               "-o", str(tmp_path / "r.csv"), timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "is not a number of worker processes" in proc.stderr.splitlines()[-1]
    assert not (tmp_path / "r.csv").exists()


def test_workers_beyond_the_cores_are_warned_of_and_beyond_the_bound_refused_unless_asked(tmp_path):
    from auv_cosim.arguments import MAX_WORKERS_PER_CORE, check_workers

    cores = os.cpu_count() or 1
    proc = cli("sweep", str(ROOT / "studies" / "robustness.toml"), "--workers", str(20 * cores), "--no-build",
               "-o", str(tmp_path / "r.csv"), timeout=60)  # fmt: skip
    assert proc.returncode == 1 and f"more than {MAX_WORKERS_PER_CORE} per core" in one_line(proc)
    assert "--oversubscribe" in proc.stderr and not (tmp_path / "r.csv").exists()
    with pytest.raises(CosimError):
        check_workers(MAX_WORKERS_PER_CORE * cores + 1)
    check_workers(MAX_WORKERS_PER_CORE * cores + 1, oversubscribe=True)  # asked: allowed
    import logging

    records: list[logging.LogRecord] = []
    handler = logging.Handler()
    handler.emit = records.append
    logger = logging.getLogger("auv_cosim")
    level = logger.level  # an in-process command of an earlier test (-q) may have raised it
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING)
    try:
        check_workers(cores + 1)
        check_workers(cores)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    assert len(records) == 1 and "more than the" in records[0].getMessage()


# ------------------------------------------------------------------ 15. numbers
@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1_0", "５"])
def test_a_step_timeout_that_is_no_time_limit_is_refused_before_any_folder(tmp_path, hostile, value):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    proc = cli("run", str(system), "-o", str(tmp_path / "out"), f"--step-timeout={value}", "--no-progress")
    assert proc.returncode == 2 and "is not a time limit" in proc.stderr.splitlines()[-1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["５００", "١٢٣", "1_000", "0x10", "１e3"])
def test_set_accepts_exactly_the_numbers_a_parameter_set_accepts(tmp_path, hostile, value):
    """Case 15: what the .ssv schema refuses, --set refuses too (Python's int and float take other scripts'
    digits and underscores); the plain forms are still numbers."""
    from orchestrator.ssp import read_ssv

    system = hostile_system(tmp_path / "h.ssd", hostile)
    proc = cli("run", str(system), "-o", str(tmp_path / "out"), "--set", f"h.trigger_time={value}", "--no-progress")
    assert proc.returncode == 1 and "a String value cannot set the Real variable 'trigger_time'" in one_line(proc)
    ssv = tmp_path / "p.ssv"
    ssv.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/'
                   'SSP1/SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters><ssv:Parameter '
                   f'name="h.trigger_time"><ssv:Real value="{value}"/></ssv:Parameter></ssv:Parameters>'
                   "</ssv:ParameterSet>", encoding="utf-8")  # fmt: skip
    with pytest.raises(CosimError):
        read_ssv(ssv)
    for plain in ("500", "+1.5e2", "-.5", "7."):
        proc = cli("run", str(system), "-o", str(tmp_path / plain), "--set", f"h.trigger_time={plain}",
                   "--no-progress")  # fmt: skip
        assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------------ 17. log messages that were cut
def test_messages_cut_on_their_way_from_the_fmu_are_counted_in_the_run_record(tmp_path, hostile):
    """Case 17: hostile mode 10 logs a message of 64 KiB at every step; what reaches the master is cut to
    2047 bytes (fmpy's logger proxy): run.json's notes say so, and how many."""
    system = hostile_system(tmp_path / "h.ssd", hostile, mode=10)
    out = tmp_path / "out"
    proc = cli("run", str(system), "-o", str(out), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    notes = json.loads((out / "run.json").read_text())["notes"]
    lines = (out / "fmu.log").read_text().splitlines()
    assert len(lines) == 10 and all(len(line.split(": ", 1)[1]) == 2047 for line in lines)
    assert any(note.startswith("10 FMU message(s) reached 2047 bytes") and "cut" in note for note in notes), notes
    plain = cli("run", str(hostile_system(tmp_path / "p.ssd", hostile, mode=0)), "-o", str(tmp_path / "p"),
                "--no-progress")  # fmt: skip
    assert plain.returncode == 0
    assert not any("reached 2047 bytes" in n for n in json.loads((tmp_path / "p" / "run.json").read_text())["notes"])


# ------------------------------------------------------------------ 16. outputs into the source tree
@pytest.mark.parametrize("folder", ["systems", ".", "auv_core", "auv_core/data", ".git", "fmus/reference"])
def test_the_projects_own_source_folders_are_refused_as_outputs(tmp_path, hostile, folder):
    system = hostile_system(tmp_path / "h.ssd", hostile)

    def content(path: Path):  # a worktree's .git is a file
        return sorted(p.name for p in path.iterdir()) if path.is_dir() else path.read_bytes()

    before = content(ROOT / folder)
    proc = cli("run", str(system), "-o", folder, "--no-progress", cwd=ROOT)
    assert proc.returncode == 1 and "refusing to write into the project's own source folder" in one_line(proc)
    assert content(ROOT / folder) == before


def test_an_fmu_is_built_only_from_the_files_it_is_made_of(tmp_path):
    """Case 16: files that happen to lie in auv_core (a run's outputs written there before this check, a
    .pyc) are not packed into the Python FMUs."""
    from fmus.build import FmuSource, build_fmu

    strays = [ROOT / "auv_core" / "data" / "run.json", ROOT / "auv_core" / "results.csv", ROOT / "auv_core" / "fmu.log"]
    for stray in strays:
        assert not stray.exists()
    try:
        for stray in strays:
            stray.write_text("a stray output")
        fmu, _ = build_fmu(FmuSource(ROOT / "fmus" / "reference" / "reference_fmu.py", "Reference"), tmp_path,
                           force=True)  # fmt: skip
    finally:
        for stray in strays:
            stray.unlink(missing_ok=True)
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
    core = [n for n in names if n.startswith("resources/auv_core/")]
    assert core and all(n.endswith((".py", ".toml")) for n in core), core
    assert "resources/auv_core/dynamics.py" in core and "resources/auv_core/data/controllers.toml" in core


# ------------------------------------------------------------------ 12. one line, not a traceback
def test_a_damaged_ssp_and_an_entry_name_too_long_are_one_line(tmp_path, hostile):
    from hostile import with_bad_crc

    from orchestrator.ssp_archive import export_ssp

    system = hostile_system(tmp_path / "h.ssd", hostile)
    good = export_ssp(system, tmp_path / "h.ssp")
    bad = with_bad_crc(good, tmp_path / "crc.ssp", "SystemStructure.ssd")
    proc = cli("run", str(bad), "-o", str(tmp_path / "o"), "--no-progress")
    assert proc.returncode == 1 and "damaged archive: Bad CRC-32" in one_line(proc)
    long = rewrite(good, tmp_path / "long.ssp", add={"resources/" + "n" * 300 + ".txt": b"x"})
    proc = cli("run", str(long), "-o", str(tmp_path / "o"), "--no-progress")
    assert proc.returncode == 1 and "cannot extract the archive: File name too long" in one_line(proc)
    assert not (tmp_path / "o").exists()


def test_a_name_too_long_a_component_named_like_a_path_and_a_folder_that_is_not_a_run_are_one_line(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    proc = cli("run", str(system), "-o", str(tmp_path / ("x" * 300)), "--no-progress")
    assert proc.returncode == 1 and "File name too long" in one_line(proc)
    slashed = tmp_path / "slash.ssd"
    slashed.write_text(system.read_text().replace('name="h"', 'name="a/b"').replace('"h.', '"a/b.'))
    proc = cli("export", str(slashed), "-o", str(tmp_path / "x.ssp"), "--no-build", "--set", "a/b.mode=0")
    assert proc.returncode == 1 and "component name 'a/b' cannot name its parameter set" in one_line(proc)
    (tmp_path / "compare").mkdir()
    proc = cli("animate", str(tmp_path / "compare"))
    assert proc.returncode == 1 and "results.csv" in one_line(proc) and "No such file" in proc.stderr


@needs_second_uid
def test_commands_on_a_folder_they_cannot_write_are_one_line(tmp_path, shared, fmu_paths):
    """Case 12: plot and animate on a folder their user cannot write (here: another user's)."""
    run = shared / "run"
    proc = cli("run", "systems/dlismc.ssd", "--stop-time", "1", "-o", str(run), "--no-build", "-q", cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    for path in run.iterdir():
        os.chmod(path, 0o644)
    os.chmod(run, 0o755)
    env = {"HOME": str(shared), "MPLCONFIGDIR": str(shared / "mpl"), "AUV_COSIM_FMU_CACHE": "off"}
    for args in (["plot", str(run)], ["animate", str(run)]):
        proc = subprocess.run(["setpriv", "--reuid", "nobody", "--regid", "nogroup", "--clear-groups", str(CLI),
                               *args], capture_output=True, text=True, timeout=180,
                              env={**os.environ, **env}, cwd=shared)  # fmt: skip
        assert proc.returncode == 1 and "permission denied" in one_line(proc), (args, proc.stderr)


COLUMNS = {"sample": "int", "key": "str", "status": "str", "iae": "float"}


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_hand_edited_or_damaged_sweep_results_are_one_line_errors_on_resume_and_plot(tmp_path, suffix):
    """Case 12: text in a metric of a hand-edited CSV, a garbage .study.json, a truncated or foreign Parquet
    part: --resume and sweep-plot say so in one line (a StudyError naming the file), no traceback."""
    from orchestrator.sweeps.spec import StudyError
    from orchestrator.sweeps.store import ResultsFile, meta_path, read_rows

    path = tmp_path / f"r{suffix}"
    store, _ = ResultsFile.open(path, COLUMNS, {}, None)
    store.write({"sample": 0, "key": "k0", "status": "completed", "iae": 1.5})
    store.close()
    if suffix == ".csv":
        path.write_text(path.read_text().replace("1.5", "one and a half"))
        with pytest.raises(StudyError, match="line 2: iae = 'one and a half' is not a float"):
            ResultsFile.open(path, COLUMNS, {}, None, resume=True)
    else:
        part = next(path.glob("part-*.parquet"))
        part.write_bytes(part.read_bytes()[:40])  # cut short
        with pytest.raises(StudyError, match="cannot be read as Parquet"):
            read_rows(path)
    proc = cli("sweep-plot", str(path), "-o", str(tmp_path / "plots"))
    assert proc.returncode == 1 and str(path) in one_line(proc)
    meta_path(path).write_text("{ this is not json")
    with pytest.raises(StudyError, match="is not the study record a sweep writes"):
        ResultsFile.open(path, COLUMNS, {}, None, resume=True)
    proc = cli("sweep-plot", str(path), "-o", str(tmp_path / "plots"))
    assert proc.returncode == 1 and "is not the study record a sweep writes" in one_line(proc)
