"""The Python FMUs' own FMI library (fmus/pybridge/fmi2_python.c) as hosts see it.

It replaces pythonfmu 0.7's prebuilt binary, which destroys a global C++ object twice at process exit
(docs/DECISIONS.md, "FMUs and pythonfmu"): processes that load our FMUs exit cleanly, valgrind finds the
fault in pythonfmu's binary and nothing in ours, a host without Python runs them without LD_PRELOAD, and
a Python exception is an fmi2Error logged as one line, after which the instance can be reset or freed.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmu_harness import StandaloneFmu
from fmu_library_hosts import LOADER_SUPPRESSION, USER_SCRIPT, error_reports

from fmus.auvfmu import ERROR_CATEGORY, ERROR_FORMAT
from fmus.build_bridge import pythonfmu_library, with_library
from fmus.build_c import fmi_headers_dir

TESTS = Path(__file__).resolve().parent
PYTHON_FMUS = ("AuvPlant", "Disturbance", "Reference", "DlismcController", "PidController", "DlpidController")
PROCESSES = 20


def clean_env() -> dict[str, str]:
    """The environment of a user's process: nothing that points Python or the loader at our sources."""
    drop = ("PYTHONPATH", "PYTHONHOME", "LD_PRELOAD", "LD_LIBRARY_PATH")
    return {k: v for k, v in os.environ.items() if k not in drop}


# ------------------------------------------------------------------------------ exit status of hosts
def test_processes_that_load_run_and_free_every_fmu_all_exit_0(fmu_paths, tmp_path):
    # pythonfmu's binary made such processes abort at exit ("corrupted double-linked list", status 134)
    # in 15 of 17 runs on a user's machine; how often depends on the heap, hence many processes.
    script = tmp_path / "user.py"
    script.write_text(USER_SCRIPT)
    paths = [str(fmu_paths[name]) for name in PYTHON_FMUS]

    def run(_):
        proc = subprocess.run(
            [sys.executable, str(script), *paths], capture_output=True, text=True, timeout=300, env=clean_env()
        )
        return proc.returncode, proc.stdout.strip().splitlines()[-1:], proc.stderr[-500:]

    with ThreadPoolExecutor(max_workers=2) as pool:
        outcomes = list(pool.map(run, range(PROCESSES)))
    failed = [o for o in outcomes if o[0] != 0 or o[1] != ["done"]]
    assert not failed, f"{len(failed)} of {PROCESSES} processes failed: {failed[:3]}"


# ----------------------------------------------------------------------------------------- valgrind
VALGRIND_SCRIPT = textwrap.dedent(
    """
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    provoke = sys.argv[1] == "--errors"  # pythonfmu's binary cannot take these: it dies at the first error
    for path in sys.argv[2:]:
        md = read_model_description(path)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName="v",
                          modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for n in range(5):
            slave.doStep(n * 0.01, 0.01)
        state = slave.getFMUstate()
        slave.setFMUstate(slave.deSerializeFMUstate(slave.serializeFMUstate(state)))
        slave.freeFMUstate(state)
        for kind in ("Real", "Integer", "Boolean", "String"):
            vrs = [v.valueReference for v in md.modelVariables if v.type == kind]
            if vrs:
                getattr(slave, "get" + kind)(vrs)
        if provoke:
            try:
                slave.getReal([10**6])
            except FMICallException:
                pass
            slave.reset()
        slave.terminate()
        slave.freeInstance()
    print("done")
    """
)


def valgrind(script: Path, suppressions: Path, fmus: list[Path], errors: bool) -> str:
    cmd = ["valgrind", f"--suppressions={suppressions}", "--num-callers=30", sys.executable, str(script)]
    cmd.append("--errors" if errors else "--no-errors")
    proc = subprocess.run([*cmd, *map(str, fmus)], capture_output=True, text=True, timeout=600, env=clean_env())
    assert "done" in proc.stdout, proc.stdout + proc.stderr[-3000:]
    return proc.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_valgrind_sees_pythonfmus_exit_fault_and_nothing_in_our_library(fmu_paths, tmp_path):
    script = tmp_path / "valgrind_host.py"
    script.write_text(VALGRIND_SCRIPT)
    suppressions = tmp_path / "loader.supp"
    suppressions.write_text(LOADER_SUPPRESSION)
    pythonfmus = pythonfmu_library().read_bytes()
    theirs = with_library(fmu_paths["Reference"], pythonfmus, tmp_path / "Reference.fmu")
    ours = [fmu_paths["Reference"], fmu_paths["DlismcController"]]  # Real, Integer, Boolean, String
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = [pool.submit(valgrind, script, suppressions, [theirs], False)]
        runs.append(pool.submit(valgrind, script, suppressions, ours, True))
        before, after = (run.result() for run in runs)
    # pythonfmu: at exit, finalizePythonInterpreter (in .fini_array) decrements the use count of the
    # shared_ptr<PyState> control block that the static destructor (an earlier exit handler) freed.
    fault = [b for b in error_reports(before) if "finalizePythonInterpreter" in b]
    assert fault and "free'd" in fault[0] and "createInstance" in fault[0] and "_dl_fini" in fault[0], before
    assert error_reports(after) == [], after


# --------------------------------------------------------------------------------- a host without Python
@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    host = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    cmd = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers_dir()}",
           str(TESTS / "c_host" / "fmi2_host.c"), "-o", str(host), "-ldl"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return host


STEPS, H = 20, 0.01


@pytest.mark.parametrize("name", PYTHON_FMUS)
def test_a_c_host_without_python_runs_the_fmu_and_agrees_with_fmpy(fmu_paths, fmu, c_host, tmp_path, name):
    path = fmu_paths[name]
    md = read_model_description(str(path))
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(folder)
    vrs = [str(v.valueReference) for v in outputs]
    cmd = [str(c_host), str(folder), md.coSimulation.modelIdentifier, md.guid, str(STEPS), repr(H), *vrs]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=clean_env())
    assert proc.returncode == 0, proc.stderr
    lines = {line.split()[0]: [float(x) for x in line.split()[1:]] for line in proc.stdout.splitlines()}
    # The unknown value reference was one clean error line from the slave, with no Python traceback.
    assert re.search(
        r"\[b 3 logStatusError\] \S+ instance 'b' at t = 0\.2 s: fmi2GetReal: value reference", proc.stderr
    )
    assert "Traceback" not in proc.stderr
    reference = fmu(name, "a")
    reference.initialize()
    reference.step(H, STEPS)
    expected = reference.get([v.name for v in outputs])
    assert lines["a"] == lines["b"] == [STEPS * H, *expected]


# ------------------------------------------------------------------------------------------- errors
def printf(format_: bytes) -> bytes:
    """What a host that treats the logged message as a printf format (as FMI 2.0 says) prints."""
    buffer = ctypes.create_string_buffer(4096)
    ctypes.CDLL(None).snprintf(buffer, ctypes.c_size_t(len(buffer)), ctypes.c_char_p(format_))
    return buffer.value


def test_a_python_exception_is_an_error_logged_even_with_logging_off_and_the_instance_resets(fmu_paths):
    with StandaloneFmu(fmu_paths["AuvPlant"], "e", logging_on=False) as plant:
        plant.slave.setupExperiment(startTime=0.0)
        plant.slave.setString([plant.vr("reaction_torque_mode")], ["100%"])
        plant.slave.enterInitializationMode()
        with pytest.raises(FMICallException) as failure:
            plant.slave.exitInitializationMode()
        assert failure.value.status == 3  # fmi2Error: this instance failed, not the whole process (fmi2Fatal)
        ((status, category, message),) = plant.entries  # logging off: the error, and nothing else
        assert (status, category) == (3, ERROR_CATEGORY)
        line = ERROR_FORMAT.match(printf(message.encode()).decode())
        assert line is not None and line["function"] == "fmi2ExitInitializationMode", message
        assert line["detail"].startswith("parameter reaction_torque_mode = '100%' is not one of"), line["detail"]
        # The instance is not dead: reset puts every variable back to its start value, and it runs.
        plant.slave.reset()
        assert plant.slave.getString([plant.vr("reaction_torque_mode")]) == [b"propeller"]
        plant.slave.setupExperiment(startTime=0.0)
        plant.slave.enterInitializationMode()
        plant.slave.exitInitializationMode()
        plant.slave.doStep(0.0, 0.01)
        assert plant.slave.getReal([plant.vr("x")])[0] == pytest.approx(10.0)
        plant.slave.terminate()
        assert not plant.fatal  # so that leaving the block frees the instance


def test_an_error_after_an_earlier_logged_error_is_logged_too(fmu_paths):
    with StandaloneFmu(fmu_paths["AuvPlant"], "e", logging_on=False) as plant:
        plant.slave.setupExperiment(startTime=0.0)
        plant.slave.setString([plant.vr("reaction_torque_mode")], ["100%"])
        plant.slave.enterInitializationMode()
        with pytest.raises(FMICallException):
            plant.slave.exitInitializationMode()  # logs an Error (the bad parameter)
        plant.entries.clear()
        vr, null = (ctypes.c_uint * 1)(plant.vr("reaction_torque_mode")), (ctypes.c_char_p * 1)(None)
        with pytest.raises(FMICallException):  # fails in the library before any Python call of the slave
            plant.slave.fmi2SetString(plant.slave.component, vr, 1, null)
        assert [(status, category) for status, category, _ in plant.entries] == [(3, ERROR_CATEGORY)], plant.entries
        assert "fmi2SetString: ValueError: value 0 is a null pointer" in plant.entries[0][2]
        assert not plant.fatal  # so that leaving the block frees the instance


def test_a_missing_compiler_names_the_python_fmus_library_and_offers_no_skip():
    from fmus.build import BuildError
    from fmus.build_bridge import bridge_info

    missing = r"C compiler 'no-such-gcc' not found on PATH: the Python FMUs' FMI library"
    with pytest.raises(BuildError, match=missing) as exc:
        bridge_info("no-such-gcc")
    assert "C twins" not in str(exc.value) and "skip" not in str(exc.value)  # it is needed: nothing to skip


def test_an_unexpected_exception_is_one_line_and_its_traceback_when_logging_is_on(fmu_paths):
    with StandaloneFmu(fmu_paths["Reference"], "e", logging_on=True) as reference:
        # Raised in auvfmu (a state without its keys) and in the library's own call of the slave class
        # (bytes that are no JSON): the same one-line format, the traceback as a debug message.
        for call, function, detail in (
            (lambda: reference.slave.setFMUstate(reference.slave.deSerializeFMUstate(b"{}")), "fmi2SetFMUstate",
             "KeyError: 'values'"),
            (lambda: reference.slave.deSerializeFMUstate(b"not JSON"), "fmi2DeSerializeFMUstate",
             "JSONDecodeError: Expecting value"),
        ):  # fmt: skip
            reference.entries.clear()
            with pytest.raises(FMICallException):
                call()
            errors = [r for r in reference.entries if r[0] >= 3]
            assert [e[1] for e in errors] == [ERROR_CATEGORY], reference.entries
            line = ERROR_FORMAT.match(printf(errors[0][2].encode()).decode())
            assert line is not None and line["instance"] == "e" and line["function"] == function, errors
            assert line["detail"].startswith(detail), line["detail"]
            tracebacks = [r for r in reference.entries if r[1] == "logAll" and "Traceback" in r[2]]
            assert len(tracebacks) == 1 and tracebacks[0][0] == 0, reference.entries
        assert not reference.fatal  # so that leaving the block frees the instance


INTERRUPTED = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(sys.argv[1])
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="i",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["hang_at"]], [0.05])
    s.enterInitializationMode()
    s.exitInitializationMode()
    threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
    status = None
    try:
        try:
            for n in range(10):
                s.doStep(n * 0.01, 0.01)  # hangs in Python at t = 0.05 until Ctrl-C
        except FMICallException as exc:
            status = exc.status
        time.sleep(2)  # an interrupt still pending is raised here at the latest
        print("not interrupted", status)
    except KeyboardInterrupt:
        print("interrupted", status)
    s.freeInstance()
    """
)


def test_ctrl_c_inside_an_fmu_reaches_the_python_host(blocks, tmp_path):
    # Python raises KeyboardInterrupt in whatever Python code runs, here the slave's busy loop; the
    # library ends the call with fmi2Error and hands the interrupt back to the host.
    script = tmp_path / "interrupted.py"
    script.write_text(INTERRUPTED)
    proc = subprocess.run(
        [sys.executable, str(script), str(blocks["MasterTestIntegrator"])],
        capture_output=True, text=True, timeout=120, env=clean_env(),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    # "interrupted 3" (doStep returned fmi2Error first) or "interrupted None" (the host's KeyboardInterrupt
    # arrived while fmpy was raising its FMICallException): the host is interrupted either way.
    assert proc.stdout.splitlines()[-1].split()[0] == "interrupted", proc.stdout + proc.stderr
    assert "MasterTestIntegrator instance 'i': fmi2DoStep: KeyboardInterrupt" in proc.stdout  # fmpy prints the log
