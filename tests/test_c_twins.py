"""The C twins of the FMUs (fmus/build_c.py, docs/C_FMU.md) against their Python twins.

Each C twin declares its Python twin's interface element for element, gives the same numbers standalone
under the same inputs, and the all-C closed loops follow the Python ones; the mixed systems run; the C
FMUs pass fmpy's and fmu-manipulation-toolbox's checks, run in a plain C host (under valgrind) and in
libcosim, and build reproducibly. The Python reference loops are run once per session and shared.
"""

from __future__ import annotations

import hashlib
import math
import re
import shutil
import subprocess
import zipfile
from ctypes import CDLL
from functools import cache
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from c_host import have_valgrind, plan_for_system, rows, run_host
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_checkers import assert_fmutool_clean
from fmu_harness import StandaloneFmu

from auv_core.control.common import MEASURED, REFERENCE
from auv_core.names import AXES
from auv_core.params import STATE_NAMES
from auv_cosim.scenarios import Scenario
from auv_cosim.systems import C_SYSTEMS, MIXED_C_SYSTEMS, write_c_systems
from auv_cosim.verification.agreement import RELAY_HORIZON
from fmus.build_c import COPIED_ELEMENTS, build_c_fmu, c_twins, fmi_headers_dir
from orchestrator.execution import simulate

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
C_DIR = SYSTEMS / C_SYSTEMS
TWINS = c_twins("2.0")
H = 0.01
STOP = 100.0
FMI2_ERROR = 3
STATES = [f"plant.{n}" for n in STATE_NAMES]
POSE = STATES[:6]
CLOSED_LOOPS = [(s, c, p) for s in (1, 2) for c in ("dlismc", "pid", "dlpid") for p in ("paper", "tuned")
                if not (c == "pid" and p == "tuned")]  # fmt: skip
SMOOTH_TOLERANCE = 1e-9
"""m and rad: the all-C closed loop against the Python one over 100 s (a relay-like preset: up to its horizon)."""


@cache
def python_run(scene: int, controller: str, preset: str, stop_time: float = STOP, algorithm: str = "gauss-seidel"):
    """The Python closed loop of a scenario, every Real of every component recorded (run once per session)."""
    case = Scenario(scene, controller, preset)
    return simulate(case.system(SYSTEMS), stop_time=stop_time, step_size=H, algorithm=algorithm,
                    parameter_sets=case.parameter_sets(SYSTEMS), record=["*"])  # fmt: skip


def c_run(scene: int, controller: str, preset: str, system: str | None = None, stop_time: float = STOP,
          algorithm: str = "gauss-seidel"):  # fmt: skip
    case = Scenario(scene, controller, preset)
    return simulate(C_DIR / f"{system or controller}.ssd", stop_time=stop_time, step_size=H, algorithm=algorithm,
                    parameter_sets=case.parameter_sets(SYSTEMS), record=["*"])  # fmt: skip


def max_difference(a, b, columns, until: float | None = None) -> float:
    keep = slice(None) if until is None else a["time"] <= until + 1e-9
    assert np.array_equal(a["time"], b["time"])
    return max(float(np.max(np.abs(a[c][keep] - b[c][keep]))) for c in columns)


# ------------------------------------------------------------------------------------- interface
def canonical(root: ElementTree.Element, tag: str) -> str | None:
    node = root.find(tag)
    return None if node is None else ElementTree.canonicalize(ElementTree.tostring(node), strip_text=True)


@pytest.mark.parametrize("twin", TWINS)
def test_the_c_twin_declares_its_python_twins_interface_element_for_element(fmu_paths, c_fmus, twin):
    python, c = fmu_paths[TWINS[twin].python_twin], c_fmus[twin]
    roots = [ElementTree.fromstring(zipfile.ZipFile(p).read("modelDescription.xml")) for p in (python, c)]
    for tag in COPIED_ELEMENTS:
        assert canonical(roots[1], tag) == canonical(roots[0], tag), f"{twin}: {tag} differs from {python.name}"
    assert roots[0].find("ModelVariables") is not None and roots[0].find("ModelStructure") is not None

    def table(path):
        md = read_model_description(str(path))
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start, v.description,
                 v.unit, v.min, v.max) for v in md.modelVariables]  # fmt: skip

    assert table(c) == table(python)
    md = read_model_description(str(c))
    cs = md.coSimulation
    assert cs.modelIdentifier == twin and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.needsExecutionTool and md.modelName == twin


@pytest.mark.parametrize("twin", TWINS)
def test_the_c_twin_passes_fmpys_validation_and_fmutools_check(c_fmus, twin):
    assert validate_fmu(str(c_fmus[twin])) == []
    assert_fmutool_clean(c_fmus[twin])


@pytest.mark.parametrize("twin", TWINS)
def test_the_c_twin_exports_the_fmi2_functions_and_nothing_else(c_fmus, twin, tmp_path):
    header = (fmi_headers_dir() / "fmi2Functions.h").read_text()
    declared = set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+);", header))
    assert len(declared) == 44  # every FMI 2.0 function the header declares, none missed by the pattern
    library = tmp_path / f"{twin}.so"
    library.write_bytes(zipfile.ZipFile(c_fmus[twin]).read(f"binaries/linux64/{twin}.so"))
    dll = CDLL(str(library))
    assert all(hasattr(dll, name) for name in declared)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
    assert {line.split()[-1] for line in nm.stdout.splitlines() if line.split()[1] in "TDBR"} == declared
    ldd = subprocess.run(["ldd", str(library)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower()


# ------------------------------------------------------------------------------------- standalone
def drive(path: Path, parameters: dict, inputs: dict[str, np.ndarray], outputs: list[str], n: int,
          name: str = "twin", changes: dict[int, dict] | None = None) -> np.ndarray:  # fmt: skip
    """Outputs at t = 0 and after each of n steps of H, the inputs set at each point before the outputs are
    read (as the Gauss-Seidel master does); ``changes``: parameters set before step k."""
    with StandaloneFmu(path, name) as fmu:
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.set(parameters)
        fmu.slave.enterInitializationMode()
        fmu.set({k: v[0] for k, v in inputs.items()})
        fmu.slave.exitInitializationMode()
        out = []
        for k in range(n + 1):
            if changes and k in changes:
                fmu.set(changes[k])
            fmu.set({key: v[k] for key, v in inputs.items()})
            out.append(fmu.get(outputs))
            if k < n:
                fmu.step(H)
        assert all(status <= 1 for status, _ in fmu.messages), fmu.log_text
        return np.array(out)


def outputs_of(path: Path) -> list[str]:
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def recorded_inputs(run, names) -> dict[str, np.ndarray]:
    """The values that reached the inputs ``names`` in a Python closed loop (their sources' outputs)."""
    source = {n: ("plant" if n in MEASURED else "reference") for n in MEASURED + REFERENCE}
    source |= {f"tau_{a}": "controller" for a in AXES} | {f"tau_d_{a}": "disturbance" for a in AXES}
    return {n: run[f"{source[n]}.{n}"] for n in names}


def assert_twins_equal(c: np.ndarray, python: np.ndarray, what: str) -> None:
    """Bit for bit: the C cores repeat the Python operations in the same order (fmus/c_core/README.md)."""
    assert c.shape == python.shape
    difference = float(np.max(np.abs(c - python))) if c.size else 0.0
    assert np.array_equal(c, python), f"{what}: max |C - Python| = {difference:.3g}"


STANDALONE = {
    # twin: (run that supplies the inputs, parameter sets, tunable changes mid-run)
    "ReferenceC": [
        ({"scene": 1}, None),
        ({"scene": 2}, None),
        ({"scene": 0, "x_d_rate": 0.3, "psi_d_amplitude": 0.2, "psi_d_omega": 0.5}, None),
    ],
    "DisturbanceC": [({}, None), ({"noise_rms_u": 2.0, "noise_rms_q": 0.5, "noise_components": 40, "seed": 3}, None)],
    "AuvPlantC": [({}, None), ({"substeps": 3, "reaction_torque_mode": "paper", "c_cor": 2}, None)],
    "DlismcControllerC": [({}, None), ({"anti_windup": True}, {500: {"alpha1_u": 0.5, "eps_x": 0.02}})],
    "PidControllerC": [({}, None), ({"compensate_reaction_torque": True}, {400: {"Kp_x": 80.0}})],
    "DlpidControllerC": [({}, None), ({"anti_windup": True}, {300: {"Kp_u": 300.0, "nu_d_max_linear": 1.0}})],
}
CONTROLLER_OF = {"DlismcControllerC": "dlismc", "PidControllerC": "pid", "DlpidControllerC": "dlpid"}


@pytest.mark.parametrize("twin", TWINS)
def test_the_c_twin_gives_its_python_twins_outputs_bit_for_bit_standalone(fmu_paths, c_fmus, twin):
    python = fmu_paths[TWINS[twin].python_twin]
    inputs_of = [v.name for v in read_model_description(str(python)).modelVariables if v.causality == "input"]
    controller = CONTROLLER_OF.get(twin, "dlismc")
    run = python_run(1, controller, "paper" if controller == "pid" else "tuned")[:1001]  # 10 s of a 100 s loop
    n = len(run) - 1
    inputs = recorded_inputs(run, inputs_of)
    for k, (parameters, changes) in enumerate(STANDALONE[twin]):
        outputs = outputs_of(python)
        a = drive(c_fmus[twin], parameters, inputs, outputs, n, changes=changes)
        b = drive(python, parameters, inputs, outputs, n, changes=changes)
        assert_twins_equal(a, b, f"{twin} case {k} ({parameters})")
        assert np.ptp(a, axis=0).max() > 0.0  # the outputs move


@pytest.mark.parametrize("twin", TWINS)
def test_the_c_twins_fmu_state_takes_a_run_over_bit_for_bit(c_fmus, twin):
    path = c_fmus[twin]
    md = read_model_description(str(path))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = outputs_of(path)
    rng = np.random.default_rng(7)
    signal = {n: rng.normal(0.0, 0.2, 200) for n in inputs}

    def advance(fmu, start, count):
        out = []
        for k in range(start, start + count):
            fmu.set({n: s[k] for n, s in signal.items()})
            out.append(fmu.get(outputs))
            fmu.step(H)
        return np.array(out)

    with StandaloneFmu(path, "first") as fmu:
        fmu.initialize()
        advance(fmu, 0, 50)
        state, saved = fmu.slave.getFMUstate(), fmu.step_count
        ahead = advance(fmu, 50, 100)
        fmu.slave.setFMUstate(state)
        fmu.step_count = saved
        again = advance(fmu, 50, 100)
        blob = fmu.slave.serializeFMUstate(state)
        fmu.slave.freeFMUstate(state)
    np.testing.assert_array_equal(again, ahead)
    with StandaloneFmu(path, "second") as fmu:  # a fresh instance takes the run over from the bytes
        state = fmu.slave.deSerializeFMUstate(blob)
        fmu.slave.setFMUstate(state)
        fmu.slave.freeFMUstate(state)
        fmu.h, fmu.step_count = H, saved
        np.testing.assert_array_equal(advance(fmu, 50, 100), ahead)


BAD = {
    "ReferenceC": [{"scene": 3}, {"scene": 0, "y_d_omega": math.nan}, {"z_d_rate": 1.0}],
    "DisturbanceC": [{"noise_components": 0}, {"bias_q": math.inf}, {"noise_rms_u": -10.0}, {"noise_bandwidth": -1e15}],
    "AuvPlantC": [{"m0": -1.0}, {"theta0": 1.5707}, {"substeps": 0}, {"reaction_torque_mode": "foo"}, {"Ixx": 0.5}],
    "DlismcControllerC": [{"alpha1_x": 0.0}, {"eps_r": -1.0}, {"nu_dot_filter_time": -0.1}, {"c_cor": 3}],
    "PidControllerC": [{"derivative_filter_time": -1.0}, {"tau_max": 0.0}, {"sigma": 0.5}],
    "DlpidControllerC": [{"nu_d_max_linear": 0.0}, {"Kd_r": math.nan}, {"reaction_torque_mode": ""}],
}


def parameter_error(path: Path, parameters: dict, name: str) -> tuple[int, str]:
    """(status of fmi2ExitInitializationMode, the 'parameter ...' text of the log) for a bad parameter set."""
    fmu = StandaloneFmu(path, name)
    try:
        fmu.set(parameters)
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
        with pytest.raises(FMICallException) as exc:
            fmu.slave.exitInitializationMode()
        found = re.findall(r"parameter \S+ = .*?(?=\"\)$|$)", fmu.log_text, re.MULTILINE)  # pythonfmu adds ")
        assert found, fmu.log_text
        return exc.value.status, found[-1]
    finally:
        fmu.free()


@pytest.mark.parametrize("twin", TWINS)
def test_a_bad_parameter_is_the_python_twins_message_as_an_fmi2_error(fmu_paths, c_fmus, twin):
    for parameters in BAD[twin]:
        status, c_text = parameter_error(c_fmus[twin], parameters, "bad")
        _, python_text = parameter_error(fmu_paths[TWINS[twin].python_twin], parameters, "bad")
        assert status == FMI2_ERROR  # the Python twin's is Fatal (pythonfmu)
        assert c_text == python_text, parameters


# ------------------------------------------------------------------------------------- closed loops
@pytest.mark.parametrize("scene,controller,preset", CLOSED_LOOPS, ids=[f"s{s}-{c}-{p}" for s, c, p in CLOSED_LOOPS])
def test_the_all_c_closed_loop_follows_the_python_one(c_fmus, scene, controller, preset):
    python, c = python_run(scene, controller, preset), c_run(scene, controller, preset)
    horizon = RELAY_HORIZON.get((controller, preset))
    difference = max_difference(c, python, POSE, until=horizon)
    assert difference <= SMOOTH_TOLERANCE, f"max |C - Python| = {difference:.3g} m or rad up to {horizon or STOP} s"
    assert float(c["time"][-1]) == STOP


@pytest.mark.parametrize("suffix", MIXED_C_SYSTEMS)
@pytest.mark.parametrize("controller", ["dlismc", "pid", "dlpid"])
def test_the_mixed_systems_run_and_follow_the_python_one(c_fmus, controller, suffix):
    preset = "paper" if controller == "pid" else "tuned"
    python = python_run(1, controller, preset)
    mixed = c_run(1, controller, preset, system=f"{controller}_{suffix}", stop_time=20.0)
    difference = max_difference(mixed, python[: len(mixed)], POSE)
    assert difference <= SMOOTH_TOLERANCE, f"{controller}_{suffix}: max |mixed - Python| = {difference:.3g}"


def test_the_committed_c_systems_are_current(tmp_path):
    from auv_cosim.project import FMU_BUILD_DIR

    generated = write_c_systems(tmp_path)  # outside the project the FMUs are named by absolute paths
    committed = sorted(p.relative_to(C_DIR).as_posix() for p in C_DIR.rglob("*.ss[dv]"))
    assert sorted(p.relative_to(tmp_path).as_posix() for p in generated) == committed
    for path in generated:
        text = (C_DIR / path.relative_to(tmp_path)).read_text()
        assert path.read_text() == text.replace('source="../../build/fmus/', f'source="{FMU_BUILD_DIR.as_posix()}/'), (
            f"systems/c/{path.relative_to(tmp_path)} is stale: run `auv-cosim systems --refresh`"
        )


# ------------------------------------------------------------------------------------- hosts
HOST_LOOPS = [(1, "dlismc", "tuned"), (2, "pid", "paper"), (1, "dlpid", "tuned")]


@pytest.mark.parametrize("scene,controller,preset", HOST_LOOPS, ids=[f"s{s}-{c}-{p}" for s, c, p in HOST_LOOPS])
def test_a_plain_c_host_runs_the_all_c_loop_as_the_python_system(c_fmus, host, tmp_path, scene, controller, preset):
    case = Scenario(scene, controller, preset)
    plan, columns, _ = plan_for_system(C_DIR / f"{controller}.ssd", case.parameter_sets(SYSTEMS), tmp_path, STOP, H)
    stdout, _ = run_host(host, plan, tmp_path)
    got = rows(stdout)
    python = python_run(scene, controller, preset)
    np.testing.assert_array_equal(got[:, 0], python["time"])
    difference = max(float(np.max(np.abs(got[:, 1 + k] - python[c]))) for k, c in enumerate(columns))
    assert difference <= SMOOTH_TOLERANCE, f"host against the Python system: {difference:.3g}"


VALGRIND_ERRORS = {  # twin: a bad parameter for the host's error paths
    "AuvPlantC": ("m0", -1.0), "DisturbanceC": ("noise_components", 0), "ReferenceC": ("scene", 9),
    "DlismcControllerC": ("alpha1_x", 0.0), "PidControllerC": ("tau_max", -1.0), "DlpidControllerC": ("sigma", 2.0),
}  # fmt: skip


@pytest.mark.skipif(not have_valgrind(), reason="valgrind is not installed")
@pytest.mark.parametrize("controller", ["dlismc", "pid", "dlpid"])
def test_every_c_fmu_is_valgrind_clean_in_the_plain_c_host(c_fmus, host, tmp_path, controller):
    case = Scenario(1, controller, "paper")
    plan, _, fmus = plan_for_system(C_DIR / f"{controller}.ssd", case.parameter_sets(SYSTEMS), tmp_path, 5.0, H,
                                    checks=True)  # fmt: skip
    for u in fmus.values():
        name, value = VALGRIND_ERRORS[u.model_identifier]
        line = u.set_line("x", name, value).split(maxsplit=2)[2]  # "<type> <vr> <value>"
        plan += f"check-errors {u.folder} {u.model_identifier} {u.guid} {line}\n"
    stdout, stderr = run_host(host, plan, tmp_path, valgrind=True)
    assert "ERROR SUMMARY: 0 errors" in stderr and "definitely lost" not in stderr, stderr[-3000:]
    assert stdout.count("values equal after restore") == 4 and stdout.count(" logged") == 4


def test_libcosim_runs_the_c_twins_as_our_master_does_with_jacobi(c_fmus):
    from libcosim_run import run_in_libcosim

    scene, controller, preset = 1, "dlpid", "tuned"
    case = Scenario(scene, controller, preset)
    ours = c_run(scene, controller, preset, stop_time=20.0, algorithm="jacobi")
    theirs = run_in_libcosim(C_DIR / f"{controller}.ssd", case.parameter_sets(SYSTEMS), 20.0, H, POSE)
    ours = ours[1:]  # libcosim's observer reports from the first step on
    assert len(theirs["time"]) == len(ours) == 2000
    np.testing.assert_allclose(theirs["time"], ours["time"], rtol=0, atol=1e-12)
    difference = max(float(np.max(np.abs(theirs[c] - ours[c]))) for c in POSE)
    assert difference <= SMOOTH_TOLERANCE, f"libcosim against our Jacobi master: {difference:.3g}"


# ------------------------------------------------------------------------------------- build
def test_the_c_twins_build_byte_for_byte_reproducibly(fmu_paths, c_fmus, tmp_path):
    """A fresh build of every C twin is the one in build/fmus byte for byte (built by the session, or
    found current from an earlier one), and a current FMU is not rebuilt."""

    def digest(path):
        return hashlib.sha256(path.read_bytes()).hexdigest()

    for path in fmu_paths.values():  # the current Python twins beside them: only the C twins are built here
        shutil.copy(path, tmp_path / path.name)
    for twin in TWINS:
        fresh, rebuilt = build_c_fmu(twin, tmp_path, force=True)
        assert rebuilt and digest(fresh) == digest(c_fmus[twin]), twin
        assert build_c_fmu(twin, tmp_path) == (fresh, False)
