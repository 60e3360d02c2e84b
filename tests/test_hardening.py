"""Issue 13's cases that need no signal: outputs written only where the user said and never through a link,
bounds, one-line errors, and the checks of cases 5, 6, 7, 15 and 17 (see docs/DECISIONS.md, "Guarantees")."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hostile import hostile_system

from auv_cosim.cli import EXIT_MEANINGS, Exit, default_run_out, main
from orchestrator.errors import CosimError
from orchestrator.execution import Execution, RunSettings, run_system, simulate
from orchestrator.faults import Watchdog
from orchestrator.observers import FMU_LOG_LIMIT, CsvRecorder, FmuLog, ProgressBar, RunRecord
from orchestrator.outputs import LOCK_NAME, FolderLock, OutputError, check_destination
from orchestrator.results import read_results
from orchestrator.ssp import write_ssd
from orchestrator.sweeps.spec import StudyError, load_study, parse_study
from orchestrator.sweeps.store import ResultsFile

CLI = Path(sys.executable).parent / "auv-cosim"
ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=120, **kw)


def one_line(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


# --------------------------------------------------------------------------- outputs (1-4, issue 16)
def test_run_refuses_another_runs_results_and_force_replaces_only_the_files_a_run_writes(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    assert cli("run", str(system), "--out", str(out), "--no-progress").returncode == 0
    (out / "notes.txt").write_text("mine")
    (out / "fig07_trajectory.png").write_bytes(b"png")
    first = (out / "run.json").read_text()
    again = cli("run", str(system), "--out", str(out), "--no-progress")
    assert again.returncode == Exit.ERROR and "holds the results of another run" in one_line(again)
    assert (out / "run.json").read_text() == first  # untouched
    assert cli("run", str(system), "--out", str(out), "--no-progress", "--force").returncode == 0
    assert (out / "notes.txt").read_text() == "mine" and (out / "fig07_trajectory.png").read_bytes() == b"png"
    assert (out / "run.json").read_text() != first and not (out / LOCK_NAME).exists()


def test_a_link_planted_in_the_output_folder_is_never_written_through(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "shared"
    out.mkdir()
    for name in ("results.csv", "run.json", "fmu.log"):
        (out / name).symlink_to(victim)
    refused = cli("run", str(system), "--out", str(out), "--no-progress")
    assert refused.returncode == Exit.ERROR and "holds the results of another run" in one_line(refused)
    assert cli("run", str(system), "--out", str(out), "--no-progress", "--force").returncode == 0
    assert victim.read_text() == "precious"  # the links were removed, not followed
    assert not any((out / n).is_symlink() for n in ("results.csv", "run.json", "fmu.log"))
    # A link that appears between the check and the write is refused by the open itself (O_NOFOLLOW)
    (out / "late.csv").symlink_to(victim)
    recorder = CsvRecorder(out / "late.csv")
    with pytest.raises(OutputError, match="symbolic link"):
        recorder.start(["h.y"], {"column_types": ["Real"]})
    RunRecord(out / "run.json").start([], {})  # a planted temporary name cannot be guessed: it is random
    assert victim.read_text() == "precious"


def test_figures_animations_and_the_applications_files_are_never_written_through_a_link(tmp_path, fmu_paths):
    """Beyond the run's own files: plot's figures, the animation, the multirate study's table, JSON and
    figure (as the report and tune write theirs) go through a private name renamed over a link planted at
    their path, which is replaced, never followed."""
    from auv_cosim.animate import animate_runs
    from auv_cosim.multirate import FIGURE, multirate_study
    from auv_cosim.plots import plot_results

    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    run_dir = tmp_path / "run"
    assert cli("run", "systems/dlismc.ssd", "--stop-time", "1", "-o", str(run_dir), "--no-build", "-q").returncode == 0
    planted = [run_dir / "fig07_trajectory.png", run_dir / "animation.gif"]
    study = tmp_path / "multirate"
    study.mkdir()
    planted += [study / "multirate.csv", study / "multirate.json", study / FIGURE]
    for link in planted:
        link.symlink_to(victim)
    plot_results(run_dir)
    animate_runs([run_dir], run_dir / "animation", frames=3, mp4=False)
    multirate_study(study, stop_time=0.2)
    assert victim.read_text() == "precious"
    for path in planted:
        assert path.is_file() and not path.is_symlink() and path.stat().st_size > 0, path
    assert not [p.name for p in (*run_dir.iterdir(), *study.iterdir()) if p.name.startswith(".")]  # no temporaries


@pytest.mark.parametrize("folder", ["/", "/etc/auv", "/usr", "/tmp", "/proc/self"])
def test_the_root_and_system_folders_are_refused_as_outputs(tmp_path, hostile, folder):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    proc = cli("run", str(system), "--out", folder, "--no-progress")
    assert proc.returncode == Exit.ERROR and "refusing to write into" in one_line(proc)
    assert not Path("/etc/auv").exists()
    with pytest.raises(OutputError):
        check_destination(folder)


@pytest.mark.parametrize("arguments,says", [
    (["--stop-time", "inf"], "must be finite"), (["--stop-time", "nan"], "must be finite"),
    (["--stop-time", "1e300", "--step", "1e-300"], "--max-steps"),
    (["--stop-time", "100", "--step", "1e-6"], "--max-steps"),
    (["--set", "h.trigger_time=1e400"], "outside the range of a Real"), (["--set", "nonsense"], "component.variable"),
    (["--record-every", "0"], "record_every"),
    (["--start-time", "1e16", "--stop-time", "1.0000000000000008e16", "--step", "0.5"], "not distinct in float64"),
])  # fmt: skip
def test_a_run_that_fails_on_its_arguments_says_so_in_one_line_and_creates_no_output_folder(
    tmp_path, hostile, arguments, says
):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    out = tmp_path / "out"
    proc = cli("run", str(system), "--out", str(out), "--no-progress", *arguments)
    assert proc.returncode == Exit.ERROR and says in one_line(proc)
    assert not out.exists()


def test_the_step_limit_is_a_default_the_user_can_raise(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile, stop=1.0, step=1e-6)
    with pytest.raises(CosimError, match="1e\\+06 communication steps .* more than the limit of 100"):
        Execution(system, RunSettings(max_steps=100))
    assert Execution(system, RunSettings(max_steps=10**6)).n_steps == 10**6


def test_out_naming_a_file_and_a_system_file_that_is_not_utf8_are_one_line_errors(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile)
    (tmp_path / "a_file").write_text("x")
    proc = cli("run", str(system), "--out", str(tmp_path / "a_file"), "--no-progress")
    assert proc.returncode == Exit.ERROR and "is an existing file, not a folder" in one_line(proc)
    bad = tmp_path / "bad.ssd"
    bad.write_bytes(system.read_bytes().replace(b'name="h"', b'name="h\xff"', 1))
    proc = cli("run", str(bad), "--out", str(tmp_path / "o"), "--no-progress")
    assert proc.returncode == Exit.ERROR and str(bad) in one_line(proc) and "Invalid bytes" in proc.stderr
    ssv = tmp_path / "bad.ssv"
    ssv.write_bytes(
        b'<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/'
        b'SSP1/SystemStructureParameterValues" version="1.0" name="\xe9"><ssv:Parameters/>'
        b"</ssv:ParameterSet>"
    )
    proc = cli("run", str(system), "-p", str(ssv), "--out", str(tmp_path / "o"), "--no-progress")
    assert proc.returncode == Exit.ERROR and str(ssv) in one_line(proc)
    proc = cli("validate", str(bad), str(ssv), str(system))  # every file is reported
    assert proc.returncode == 1 and proc.stdout.count("PROBLEMS:") == 2
    assert "3 file(s) checked, 2 with problems" in proc.stdout
    assert not (tmp_path / "o").exists()


def test_a_real_beyond_float64_in_a_parameter_set_is_refused_naming_it(tmp_path, hostile):
    ssv = tmp_path / "big.ssv"
    ssv.write_text(
        textwrap.dedent("""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0"
            name="big"><ssv:Parameters><ssv:Parameter name="h.trigger_time"><ssv:Real value="1e400"/>
            </ssv:Parameter></ssv:Parameters></ssv:ParameterSet>""")
    )
    proc = cli("run", str(hostile_system(tmp_path / "h.ssd", hostile)), "-p", str(ssv), "--no-progress",
               "--out", str(tmp_path / "o"))  # fmt: skip
    line = one_line(proc)
    assert proc.returncode == Exit.ERROR and "'h.trigger_time': 1e400 is outside the range of a Real" in line


def test_a_second_run_on_a_locked_folder_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from orchestrator.outputs import FolderLock
        FolderLock({str(out)!r}).acquire()
        print("locked", flush=True)
        time.sleep(60)""")], stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match=f"another run is writing here \\(pid {holder.pid}\\)"):
            FolderLock(out).acquire()
    finally:
        holder.kill()
        holder.wait()
    lock = FolderLock(out).acquire()  # the lock went with its process: no stale lock
    lock.release()


def test_two_runs_into_one_folder_at_once_do_not_both_run(tmp_path, hostile):
    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    out = tmp_path / "out"
    first = subprocess.Popen([str(CLI), "run", str(system), "--out", str(out), "--no-progress"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (out / "run.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = cli("run", str(system), "--out", str(out), "--no-progress", "--force")
        assert second.returncode == Exit.ERROR and f"pid {first.pid}" in one_line(second)
    finally:
        first.terminate()
        first.communicate(timeout=60)
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"


def test_runs_of_one_system_with_different_values_get_different_default_folders(tmp_path):
    plain = default_run_out("systems/pid.ssd", [], {})
    assert plain == Path("results/pid")
    a = default_run_out("systems/pid.ssd", [], {"plant.m0": 200.0})
    b = default_run_out("systems/pid.ssd", [], {"plant.m0": 210.0})
    c = default_run_out("systems/pid.ssd", ["systems/parameters/scene2.ssv"], {})
    assert len({plain, a, b, c}) == 4 and a == default_run_out("systems/pid.ssd", [], {"plant.m0": 200.0})
    assert all(p.parent == Path("results") and p.name.startswith("pid_") for p in (a, b, c))


# ------------------------------------------------------------------------------------------ sweeps
COLUMNS = {"sample": "int", "key": "str", "status": "str"}


def test_sweep_force_never_removes_a_folder_tree(tmp_path):
    results = tmp_path / "results"
    (results / "run1").mkdir(parents=True)
    (results / "run1" / "results.csv").write_text("precious")
    with pytest.raises(StudyError, match="is a folder"):
        ResultsFile.open(results, COLUMNS, {}, {}, force=True)
    parquet = tmp_path / "r.parquet"
    parquet.mkdir()
    (parquet / "notes.txt").write_text("mine")
    (parquet / "part-000000.parquet").write_bytes(b"old")
    with pytest.raises(StudyError, match="holds files a sweep did not write"):
        ResultsFile.open(parquet, COLUMNS, {}, {}, force=True)
    assert (results / "run1" / "results.csv").read_text() == "precious" and (parquet / "notes.txt").exists()
    (parquet / "notes.txt").unlink()
    store, _ = ResultsFile.open(parquet, COLUMNS, {}, {}, force=True)  # only a sweep's own files: replaced
    store.close()
    assert not (parquet / "part-000000.parquet").exists() and (parquet / "_study.json").is_file()


@pytest.mark.parametrize("name", ["../escape", "/etc/evil", "a/b", "..", ".hidden", "tab\there", ""])
def test_a_study_name_is_a_plain_file_name(tmp_path, name):
    with pytest.raises(StudyError, match="must be a plain file name"):
        parse_study({"study": {"name": name}}, tmp_path / "s.toml")


def test_a_study_file_that_is_not_utf8_is_one_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(b'[study]\nname = "\xff"\n')
    proc = cli("sweep", str(path), "--no-build")
    assert proc.returncode == Exit.ERROR and "not UTF-8" in one_line(proc)


def test_samples_are_made_lazily_and_a_huge_study_is_refused_unless_asked(tmp_path, fmu_paths):
    path = tmp_path / "huge.toml"
    path.write_text(
        textwrap.dedent(f"""
        [study]
        system = "{ROOT / "systems" / "dlismc.ssd"}"
        samples = 1_000_000_000
        seed = 1
        stop_time = 1.0
        [random]
        "disturbance.phase_u" = {{ distribution = "uniform", low = 0.0, high = 1.0 }}
        """)
    )
    with pytest.raises(StudyError, match="1000000000 samples .* more than the limit of 1000000"):
        load_study(path)
    study = load_study(path, max_samples=None)
    samples = study.iter_samples(skip={0})
    assert study.n_samples == 10**9 and next(samples).index == 1  # no list of 10^9 samples was made


# ------------------------------------------------------------------------------------------- bounds
def test_fmu_log_stops_at_its_limit_and_run_json_says_so(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile, mode=10)  # a long message at each of 10 steps
    out = tmp_path / "out"
    limit = 10_000  # fmpy's logger cuts each message to 2 KiB: 4 lines fit, the 5th is cut, 5 more are dropped
    observers = [FmuLog(out / "fmu.log", limit=limit), CsvRecorder(out / "results.csv"), RunRecord(out / "run.json")]
    Execution(system, observers=observers).run()
    assert (out / "fmu.log").stat().st_size <= limit
    notes = json.loads((out / "run.json").read_text())["notes"]
    assert any("fmu.log stopped at its limit of" in n and "6 later message(s)" in n for n in notes), notes
    assert FMU_LOG_LIMIT == 100 * 2**20


FULL_DISK = """
set -e
mount -t tmpfs -o {options} tmpfs "$DISK"
set +e
"$CLI" run "$SYSTEM" --out "$DISK/out" --no-progress {extra} 2> "$SAVE/stderr"
echo $? > "$SAVE/code"
cp -r "$DISK/out" "$SAVE/" 2> /dev/null
exit 0
"""


def run_on_a_small_disk(tmp_path: Path, system: Path, options: str, extra: str = "") -> tuple[int, str, Path]:
    """`auv-cosim run` writing to a tmpfs of its own (in a user and mount namespace: no privileges needed)."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1)")
    disk, save = tmp_path / "disk", tmp_path / "save"
    disk.mkdir()
    save.mkdir()
    script = FULL_DISK.format(options=options, extra=extra)
    env = {**os.environ, "DISK": str(disk), "SAVE": str(save), "CLI": str(CLI), "SYSTEM": str(system)}
    proc = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script], env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    if proc.returncode != 0 or not (save / "code").exists():
        pytest.skip(f"cannot mount a tmpfs in a user namespace here: {proc.stderr.strip()[:200]}")
    return int((save / "code").read_text()), (save / "stderr").read_text(), save / "out"


@pytest.mark.parametrize("writer", ["process", "inline"])
def test_a_full_disk_keeps_every_whole_row_and_records_no_space_left(tmp_path, hostile, writer):
    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    code, stderr, out = run_on_a_small_disk(tmp_path, system, "size=256k",
                                            "--inline-csv" if writer == "inline" else "")  # fmt: skip
    assert code == Exit.ERROR and "no space left" in stderr and len(stderr.strip().splitlines()) == 1, stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "no space left" in info["error"]["message"]
    assert info["error"]["file"].endswith("results.csv")
    text = (out / "results.csv").read_bytes()
    assert text.endswith(b"\n")  # cut at a row boundary, never inside a number
    results = read_results(out)
    n = np.arange(len(results))
    assert len(results) > 1000 and np.allclose(results["time"], n * 0.01)  # every whole row, in order
    assert np.allclose(results["h.y"], results["time"])


def test_a_read_only_output_disk_is_one_line(tmp_path, hostile):
    code, stderr, out = run_on_a_small_disk(tmp_path, hostile_system(tmp_path / "h.ssd", hostile), "ro,size=64k")
    assert code == Exit.ERROR and "read-only file system" in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_a_file_size_limit_is_one_line_with_whole_rows_kept(tmp_path, hostile):
    """RLIMIT_FSIZE (EFBIG) exercises the same path as a full disk where no tmpfs can be made."""
    import resource

    system = hostile_system(tmp_path / "long.ssd", hostile, stop=1e4, step=0.01)
    out = tmp_path / "out"
    proc = subprocess.run([str(CLI), "run", str(system), "--out", str(out), "--no-progress", "--inline-csv"],
                          capture_output=True, text=True, timeout=300,
                          preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000)))  # fmt: skip
    assert proc.returncode == Exit.ERROR and "file too large" in one_line(proc)
    assert (out / "results.csv").read_bytes().endswith(b"\n")
    assert json.loads((out / "run.json").read_text())["status"] == "failed"


# --------------------------------------------------------------------------- errors and the exit codes
def test_main_reports_our_errors_in_one_line_and_lets_a_bug_be_a_bug(monkeypatch, capsys):
    import auv_cosim.cli as cli_module

    def bug(args):
        raise KeyError("a bug of ours")

    monkeypatch.setattr(cli_module, "cmd_validate", bug)
    with pytest.raises(KeyError):
        main(["validate"])

    def ours(args):
        raise CosimError("bad value", file="x.ssd", variable="k")

    monkeypatch.setattr(cli_module, "cmd_validate", ours)
    assert main(["validate"]) == Exit.ERROR
    assert capsys.readouterr().err == "auv-cosim validate: error: x.ssd, variable 'k': bad value\n"
    assert main(["validate", "--debug"]) == Exit.ERROR and "Traceback" in capsys.readouterr().err


def test_the_exit_codes_are_one_table_in_help_and_readme():
    help_text = cli("--help").stdout
    readme = (ROOT / "README.md").read_text()
    assert set(EXIT_MEANINGS) == set(Exit)
    for code in Exit:
        assert f"  {int(code):<4d} {EXIT_MEANINGS[code]}" in help_text
        assert f"| {int(code)} |" in readme, code


def test_progress_is_a_bar_on_a_terminal_plain_lines_elsewhere_and_nothing_when_quiet():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    def drive(stream, **kw):
        bar = ProgressBar(100, "sys", stream=stream, delay=0.0, interval=0.0, **kw)
        bar.start([], {})
        for n in range(0, 101, 10):
            bar.sample(n, n / 10, [])
        bar.finish({"steps": 100})
        return stream.getvalue()

    assert "\r" in drive(Terminal()) and "[#####" in drive(Terminal())
    plain = drive(io.StringIO())
    assert "\r" not in plain and "sys: 50.0% (50/100 steps)" in plain and plain.count("\n") == 11
    assert drive(Terminal(), quiet=True) == drive(io.StringIO(), quiet=True) == ""


# ------------------------------------------------------------------------ cases done by the engine issue
def test_names_with_commas_quotes_and_line_breaks_round_trip_and_inject_no_row(tmp_path, probe_fmu):
    names = ('a,"b"\nc', "dst\nt,1")  # component names: a line break must not start a row
    write_ssd(tmp_path / "c.ssd", "c", {names[0]: str(probe_fmu), names[1]: str(probe_fmu)},
              [(names[0], "count", names[1], "i_in")], stop_time=1.0, step_size=0.1)  # fmt: skip
    out = tmp_path / "run"
    memory = simulate(tmp_path / "c.ssd", out_dir=out, record=[f"{names[0]}.count", f"{names[1]}.i_out"])
    saved = read_results(out)
    assert saved.dtype.names == ("time", f"{names[0]}.count", f"{names[1]}.i_out")
    assert len(saved) == 11 and list(saved["time"]) == list(memory["time"])  # no injected row
    assert list(saved[f"{names[1]}.i_out"]) == list(range(11))


def test_a_header_only_results_file_reads_as_an_empty_array(tmp_path):
    (tmp_path / "results.csv").write_text('time,"a,b",c\n')
    empty = read_results(tmp_path)
    assert len(empty) == 0 and empty.dtype.names == ("time", "a,b", "c")


def test_the_watchdog_writes_the_deadline_before_the_call_it_watches():
    order = []

    class Tracing(Watchdog):
        def __setattr__(self, name, value):
            if name in ("deadline", "current"):
                order.append(name)
            super().__setattr__(name, value)

    dog = Tracing(1.0, lambda error: None)
    order.clear()
    dog.arm(object(), 0.0, "fmi2DoStep")
    assert order == ["deadline", "current"]  # a poll between the two sees no call, never a call with an old deadline


def test_integers_beyond_32_bits_are_refused_on_the_command_line(tmp_path, probe_fmu):
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(probe_fmu)}, [], stop_time=0.1, step_size=0.1)
    proc = cli("run", str(tmp_path / "s.ssd"), "--set", "p.i_start=4294967297", "--out", str(tmp_path / "o"),
               "--no-progress")  # fmt: skip
    line = one_line(proc)
    assert proc.returncode == Exit.ERROR and "outside the 32-bit range" in line and "variable 'i_start'" in line


def test_compare_run_task_reports_a_bad_run_and_never_raises(tmp_path):
    from auv_cosim.compare import Task, run_task

    outcome = run_task(Task("paper", 1, "pid", str(tmp_path / "missing.ssd"), [], str(tmp_path / "o"), 1.0, 0.1))
    assert outcome.status == "failed" and "not found" in outcome.error
    run = run_system(tmp_path / "missing.ssd")
    assert run.status == "failed" and run.error is not None
