"""The FMI 3.0 twins of the C FMUs (``AuvPlantC3.fmu``, ...; fmus/build_c.py, docs/C_FMU.md) against their
FMI 2.0 twins: the same interface, translated; the same numbers bit for bit, standalone (through fmpy's
FMI 2.0 and 3.0 slaves and its simulate_fmu) and in the paper's closed loops in our master; FMU state;
what FMI 3.0 adds and the twins do not provide is refused with a message.
"""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from twin_driver import TYPES3, Slave, io, run

from auv_cosim.scenarios import Scenario
from auv_cosim.systems import C3_SYSTEMS, C_SYSTEMS, write_c3_systems
from fmus.build_c import FMI3_SUFFIX, c_twins, fmi_headers_dir
from orchestrator.execution import simulate

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
TWINS = list(c_twins("2.0"))
H = 0.01


# ------------------------------------------------------------------------------------- interface
def table(path: Path, fmi3: bool) -> list[tuple]:
    md = read_model_description(str(path))
    return [(v.name, v.valueReference, TYPES3.get(v.type, v.type) if fmi3 else v.type, v.causality, v.variability,
             v.initial, v.start, v.description, v.unit, v.min, v.max)
            for v in md.modelVariables if v.causality != "independent"]  # fmt: skip


def structure(path: Path) -> tuple:
    md = read_model_description(str(path))

    def named(unknowns):
        return [(u.variable.name, sorted(d.name for d in (u.dependencies or []))) for u in unknowns]

    return named(md.outputs), named(md.initialUnknowns)


@pytest.mark.parametrize("twin", TWINS)
def test_the_fmi3_twin_declares_the_fmi2_twins_interface(c_fmus, twin):
    two, three = c_fmus[twin], c_fmus[twin + FMI3_SUFFIX]
    assert table(three, True) == table(two, False)
    assert structure(three) == structure(two)
    md = read_model_description(str(three))
    independent = [v for v in md.modelVariables if v.causality == "independent"]
    assert [v.name for v in independent] == ["time"] and independent[0].valueReference == len(md.modelVariables) - 1
    roots = [ElementTree.fromstring(zipfile.ZipFile(p).read("modelDescription.xml")) for p in (two, three)]
    units = [ElementTree.canonicalize(ElementTree.tostring(r.find("UnitDefinitions")), strip_text=True) for r in roots]
    assert units[0] == units[1]
    cs = md.coSimulation
    assert md.fmiVersion == "3.0" and cs.modelIdentifier == twin + FMI3_SUFFIX
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.hasEventMode  # fmpy spells them as in 2.0
    assert not cs.providesIntermediateUpdate and not cs.canReturnEarlyAfterIntermediateUpdate


@pytest.mark.parametrize("twin", TWINS)
def test_the_fmi3_twin_passes_fmpys_validation(c_fmus, twin):
    assert validate_fmu(str(c_fmus[twin + FMI3_SUFFIX])) == []


def test_the_fmi3_twins_export_every_fmi3_function_and_nothing_else(c_fmus, tmp_path):
    header = (fmi_headers_dir() / "fmi3Functions.h").read_text()
    declared = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);", header))
    assert len(declared) == 75  # every FMI 3.0 function the header declares, none missed by the pattern
    for twin in TWINS:
        name = twin + FMI3_SUFFIX
        library = tmp_path / f"{name}.so"
        library.write_bytes(zipfile.ZipFile(c_fmus[name]).read(f"binaries/x86_64-linux/{name}.so"))
        nm = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
        assert {line.split()[-1] for line in nm.stdout.splitlines() if line.split()[1] in "TDBR"} == declared, name


# ------------------------------------------------------------------------------------- numbers
STANDALONE = {  # twin: (parameters, tunable changes before step k)
    "ReferenceC": ({"scene": 0, "x_d_rate": 0.3, "psi_d_amplitude": 0.2, "psi_d_omega": 0.5}, None),
    "DisturbanceC": ({"noise_rms_u": 2.0, "noise_rms_q": 0.5, "noise_components": 40, "seed": 3}, None),
    "AuvPlantC": ({"substeps": 3, "reaction_torque_mode": "paper", "c_cor": 2}, None),
    "DlismcControllerC": ({"anti_windup": True}, {150: {"alpha1_u": 0.5, "eps_x": 0.02}}),
    "PidControllerC": ({"compensate_reaction_torque": True}, {100: {"Kp_x": 80.0}}),
    "DlpidControllerC": ({"anti_windup": True}, {120: {"Kp_u": 300.0, "nu_d_max_linear": 1.0}}),
}  # fmt: skip


@pytest.mark.parametrize("twin", TWINS)
def test_the_fmi3_twin_gives_the_fmi2_twins_outputs_bit_for_bit_standalone(c_fmus, twin):
    """Random inputs (the plant's around a hover, the controllers' around a path), 300 steps, with tunable
    parameters changed mid-run: every output of every step equal."""
    inputs, _ = io(c_fmus[twin])
    rng = np.random.default_rng(11)
    signal = {n: rng.normal(0.0, 0.3, 301) for n in inputs}
    parameters, changes = STANDALONE[twin]
    a = run(c_fmus[twin], parameters, signal, 300, changes)
    b = run(c_fmus[twin + FMI3_SUFFIX], parameters, signal, 300, changes)
    assert np.ptp(a, axis=0).max() > 0.0  # the outputs move
    assert np.array_equal(a, b), f"{twin}: max |FMI 3.0 - FMI 2.0| = {np.max(np.abs(a - b)):.3g}"


@pytest.mark.parametrize("twin", TWINS)
def test_fmpys_simulate_fmu_gives_the_fmi3_twin_the_fmi2_twins_results(c_fmus, twin):
    a = simulate_fmu(str(c_fmus[twin]), stop_time=5.0, step_size=H, output_interval=H)
    b = simulate_fmu(str(c_fmus[twin + FMI3_SUFFIX]), stop_time=5.0, step_size=H, output_interval=H)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == 501
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), f"{twin}: {name} differs"


@pytest.mark.parametrize("twin", TWINS)
def test_the_fmi3_twins_fmu_state_takes_a_run_over_bit_for_bit(c_fmus, twin):
    path = c_fmus[twin + FMI3_SUFFIX]
    inputs, outputs = io(path)
    rng = np.random.default_rng(5)
    signal = {n: rng.normal(0.0, 0.2, 200) for n in inputs}

    def advance(s, start, count):
        out = []
        for k in range(start, start + count):
            s.set({n: v[k] for n, v in signal.items()})
            out.append(s.get(outputs))
            s.step()
        return np.array(out)

    first = Slave(path, "first")
    first.init({})
    advance(first, 0, 50)
    state, saved = first.slave.getFMUState(), first.n
    ahead = advance(first, 50, 100)
    first.slave.setFMUState(state)
    first.n = saved
    np.testing.assert_array_equal(advance(first, 50, 100), ahead)
    blob = first.slave.serializeFMUState(state)
    first.slave.freeFMUState(state)
    first.free()
    second = Slave(path, "second")  # a fresh instance takes the run over from the bytes
    state = second.slave.deserializeFMUState(blob)
    second.slave.setFMUState(state)
    second.slave.freeFMUState(state)
    second.n = saved
    np.testing.assert_array_equal(advance(second, 50, 100), ahead)
    assert second.slave.getFloat64([len(second.md.modelVariables) - 1]) == [150 * H]  # time, the independent
    second.free()


def test_event_mode_and_intermediate_update_are_refused_and_early_return_never_happens(c_fmus):
    path = c_fmus["AuvPlantC" + FMI3_SUFFIX]
    messages: list[str] = []
    md = read_model_description(str(path))
    unzip = extract(str(path))
    refusals = (
        ({"eventModeUsed": True}, "event mode is not supported"),
        ({"requiredIntermediateVariables": [31]}, "intermediate update is not supported"),
    )
    for kwargs, what in refusals:
        slave = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="refused")  # fmt: skip
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(logMessage=lambda env, status, cat, msg: messages.append(msg.decode()), **kwargs)
        assert what in messages[-1] and "fmi3InstantiateCoSimulation" in messages[-1], messages
        slave.freeLibrary()
    s = Slave(path, "early", earlyReturnAllowed=True)  # allowed, not demanded: every step completes
    s.init({})
    for _ in range(10):
        s.step()  # asserts earlyReturn false and lastSuccessfulTime = t + h
    with pytest.raises(FMICallException):  # no event mode: exiting initialization entered step mode
        s.slave.enterStepMode()
    assert "fmi3EnterStepMode: not provided" in s.log[-1][1]
    s.free()


def test_a_bad_parameter_is_the_fmi2_twins_message_with_the_fmi3_function(c_fmus):
    from fmu_harness import StandaloneFmu

    fmu = StandaloneFmu(c_fmus["AuvPlantC"], "bad")  # FMI 2.0, its log captured
    fmu.set({"m0": -1.0})
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    two = fmu.messages[-1][1]
    fmu.free()
    s = Slave(c_fmus["AuvPlantC" + FMI3_SUFFIX], "bad")
    s.set({"m0": -1.0})
    s.slave.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):
        s.slave.exitInitializationMode()
    three = s.log[-1][1]
    s.free()
    assert "parameter m0 = -1.0 must be > 0" in three
    assert two.replace("AuvPlantC ", "AuvPlantC3 ").replace("fmi2", "fmi3") == three


# ------------------------------------------------------------------------------------- closed loops
LOOPS = [(s, c, p) for s in (1, 2) for c in ("dlismc", "pid", "dlpid") for p in ("paper", "tuned")
         if not (c == "pid" and p == "tuned")]  # fmt: skip


@pytest.mark.parametrize("scene,controller,preset", LOOPS, ids=[f"s{s}-{c}-{p}" for s, c, p in LOOPS])
def test_the_paper_loop_on_the_fmi3_twins_equals_the_fmi2_one_in_our_master(c_fmus, scene, controller, preset):
    """100 s at 10 ms, every recorded Real of every component, bit for bit (the relay-like paper DLISMC too)."""
    case = Scenario(scene, controller, preset)
    runs = [simulate(SYSTEMS / folder / f"{controller}.ssd", stop_time=100.0, step_size=H,
                     parameter_sets=case.parameter_sets(SYSTEMS), record=["*"])
            for folder in (C_SYSTEMS, C3_SYSTEMS)]  # fmt: skip
    two, three = runs
    assert two.dtype.names == three.dtype.names and len(two) == len(three) == 10001
    for name in two.dtype.names:
        assert np.array_equal(two[name], three[name]), f"{name}: max |FMI 3.0 - FMI 2.0| = " \
                                                      f"{np.max(np.abs(two[name] - three[name])):.3g}"  # fmt: skip


def test_the_committed_c3_systems_are_current(tmp_path):
    from auv_cosim.project import FMU_BUILD_DIR

    folder = SYSTEMS / C3_SYSTEMS
    generated = write_c3_systems(tmp_path)
    committed = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.ss[dv]"))
    assert sorted(p.relative_to(tmp_path).as_posix() for p in generated) == committed
    for path in generated:
        text = (folder / path.relative_to(tmp_path)).read_text()
        assert path.read_text() == text.replace('source="../../build/fmus/', f'source="{FMU_BUILD_DIR.as_posix()}/'), (
            f"systems/c3/{path.relative_to(tmp_path)} is stale: run `auv-cosim systems --refresh`"
        )


def test_an_fmi3_twin_builds_byte_for_byte_reproducibly(fmu_paths, c_fmus, tmp_path):
    """Rebuilt from scratch (every binary it carries, the win64 DLL where MinGW-w64 is installed), the FMI 3.0
    plant is the one in build/fmus byte for byte (the FMI 2.0 twins: tests/test_c_twins.py)."""
    import hashlib
    import shutil

    from fmus.build_c import build_c_fmu

    shutil.copy(fmu_paths["AuvPlant"], tmp_path)
    name = "AuvPlantC" + FMI3_SUFFIX
    fresh, rebuilt = build_c_fmu(name, tmp_path, force=True)
    assert rebuilt and hashlib.sha256(fresh.read_bytes()).digest() == hashlib.sha256(c_fmus[name].read_bytes()).digest()
    assert "sources/buildDescription.xml" in zipfile.ZipFile(fresh).namelist()
