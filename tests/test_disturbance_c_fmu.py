"""DisturbanceC.fmu (C, fmus/disturbance_c) standalone: a drop-in for the pythonfmu Disturbance.fmu.

Same interface and the same numbers as the Python FMU through fmpy; FMU state, errors, instance
independence and a reproducible build; and the project's plain C host (under valgrind where available).
"""

from __future__ import annotations

import hashlib
import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from c_host import Unzipped, have_valgrind, rows, run_host
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_harness import StandaloneFmu

from auv_core.disturbance import AXES, Disturbance, disturbance_preset
from fmus.build_c import HERE, _compile, build_c_fmu, c_twins, fmi_headers_dir
from fmus.errors import BuildError
from fmus.packaging import BUILD_INFO, ZIP_DATE

ROOT = Path(__file__).resolve().parents[1]
C_SOURCE = HERE / "disturbance_c" / "disturbance.c"
TWIN = c_twins()["DisturbanceC"]
OUTPUTS = [f"tau_d_{a}" for a in AXES]
H = 0.01
FMI2_ERROR = 3
HOST_CHECK_NOISE = {"noise_rms_u": 2.0, "noise_rms_r": 0.5, "noise_bandwidth": 2.0, "noise_components": 64, "seed": -5}
NOISY = {"noise_rms_u": 2.0, "noise_rms_r": 0.5, "noise_bandwidth": 2.0, "noise_components": 48, "seed": 11}


@pytest.fixture(scope="session")
def c_fmu_path(c_fmus) -> Path:
    return c_fmus["DisturbanceC"]


def record(instance: StandaloneFmu, n: int) -> np.ndarray:
    """Outputs now and after each of n more steps of H."""
    rows = [instance.get(OUTPUTS)]
    for _ in range(n):
        instance.step(H)
        rows.append(instance.get(OUTPUTS))
    return np.array(rows)


def run(path: Path, parameters: dict, n: int, start_time: float = 0.0, name: str = "disturbance") -> np.ndarray:
    with StandaloneFmu(path, name) as instance:
        instance.initialize(parameters, start_time=start_time)
        return record(instance, n)


def random_parameters(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    params = {}
    for a in AXES:
        params |= {
            f"amplitude_{a}": float(rng.uniform(-10, 10)),
            f"omega_{a}": float(rng.uniform(0, 2)),
            f"phase_{a}": float(rng.uniform(-math.pi, math.pi)),
            f"bias_{a}": float(rng.uniform(-3, 3)),
            f"noise_rms_{a}": float(rng.uniform(0, 3)) if rng.random() < 0.7 else 0.0,
        }
    params |= {
        "noise_bandwidth": float(rng.uniform(0.1, 5)),
        "noise_components": int(rng.integers(1, 65)),
        "seed": int(rng.integers(-(2**31), 2**31)),
    }
    return params


EXTREME = random_parameters(0) | {f"noise_rms_{a}": 1.0 for a in AXES} | {"noise_components": 1, "seed": 2**31 - 1}
PARAMETER_SETS = [
    ("default", {}, 0.0),
    ("random-1", random_parameters(1), 0.0),
    ("random-2", random_parameters(2), 3.7),  # and a start time other than 0
    ("random-3", random_parameters(3), 0.0),
    ("extreme-seed", EXTREME, 0.0),
]


def core_model(parameters: dict) -> Disturbance:
    """auv_core's model with the paper preset overridden by FMU parameter values."""
    params = disturbance_preset("paper")
    for j, a in enumerate(AXES):
        for key in ("amplitude", "omega", "phase", "bias", "noise_rms"):
            getattr(params, key)[j] = parameters.get(f"{key}_{a}", getattr(params, key)[j])
    for name in ("noise_bandwidth", "noise_components", "seed"):
        setattr(params, name, parameters.get(name, getattr(params, name)))
    return Disturbance(params)


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ------------------------------------------------------------------------------------- interface
def test_c_fmu_validates_with_no_problems(c_fmu_path):
    assert validate_fmu(str(c_fmu_path)) == []
    md = read_model_description(str(c_fmu_path))
    cs = md.coSimulation
    assert md.fmiVersion == "2.0" and cs.modelIdentifier == "DisturbanceC" and c_fmu_path.name == "DisturbanceC.fmu"
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.needsExecutionTool
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in md.outputs} == outputs == set(OUTPUTS)
    assert all(u.dependencies == [] for u in md.outputs)
    assert {u.variable.name for u in md.initialUnknowns} == outputs
    assert all(d.causality == "parameter" for u in md.initialUnknowns for d in u.dependencies)


def test_start_values_are_the_paper_preset_of_the_data_file(c_fmu_path):
    md = read_model_description(str(c_fmu_path))
    start = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    preset = disturbance_preset("paper")
    for j, a in enumerate(AXES):
        for key in ("amplitude", "omega", "phase", "bias", "noise_rms"):
            assert float(start[f"{key}_{a}"]) == getattr(preset, key)[j], f"{key}_{a}"
    assert float(start["noise_bandwidth"]) == preset.noise_bandwidth
    assert int(start["noise_components"]) == preset.noise_components and int(start["seed"]) == preset.seed


# ------------------------------------------------------------------------------------- numbers
@pytest.mark.parametrize("parameters,start_time", [p[1:] for p in PARAMETER_SETS], ids=[p[0] for p in PARAMETER_SETS])
def test_outputs_equal_the_python_fmu_at_every_communication_point(fmu_paths, c_fmu_path, parameters, start_time):
    n = 10000  # 100 s at h = 0.01
    python = run(fmu_paths["Disturbance"], parameters, n, start_time)
    c = run(c_fmu_path, parameters, n, start_time)
    assert c.shape == (n + 1, 6)
    np.testing.assert_allclose(c, python, rtol=0, atol=1e-12)
    if any(parameters.get(f"noise_rms_{a}", 0.0) for a in AXES):
        assert np.abs(c - (c.mean(axis=0))).max() > 0.1  # the noise is in there, not a constant


def test_outputs_in_initialization_mode_follow_the_parameters_set(fmu_paths, c_fmu_path):
    parameters = random_parameters(4)
    seen = []
    for path in (fmu_paths["Disturbance"], c_fmu_path):
        with StandaloneFmu(path, "init") as instance:
            instance.slave.setupExperiment(startTime=2.5)
            instance.slave.enterInitializationMode()
            instance.set(parameters)
            seen.append(instance.get(OUTPUTS))
            instance.slave.exitInitializationMode()
    np.testing.assert_allclose(seen[1], seen[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(seen[1], core_model(parameters)(2.5), rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------- FMU state
def test_fmu_state_get_set_and_serialize_restore_a_run_bit_for_bit(c_fmu_path):
    with StandaloneFmu(c_fmu_path, "first") as first:
        first.initialize(NOISY)
        first.step(H, 500)
        state = first.slave.getFMUstate()
        saved = first.step_count
        ahead = record(first, 500)
        first.slave.setFMUstate(state)
        first.step_count = saved
        again = record(first, 500)
        blob = first.slave.serializeFMUstate(state)
        first.slave.freeFMUstate(state)
    np.testing.assert_array_equal(again, ahead)
    # A fresh instance with default parameters, never initialized, takes the whole run over.
    with StandaloneFmu(c_fmu_path, "second") as second:
        state = second.slave.deSerializeFMUstate(blob)
        second.slave.setFMUstate(state)
        second.slave.freeFMUstate(state)
        second.h, second.step_count = H, saved
        assert second.get1("noise_bandwidth") == NOISY["noise_bandwidth"]
        taken_over = record(second, 500)
    np.testing.assert_array_equal(taken_over, ahead)


def test_a_foreign_serialized_state_is_refused(c_fmu_path):
    with StandaloneFmu(c_fmu_path, "victim") as instance:
        instance.initialize()
        with pytest.raises(FMICallException) as exc:
            instance.slave.deSerializeFMUstate(b"\0" * 372)
        assert exc.value.status == FMI2_ERROR
        assert "are not a serialized DisturbanceC state" in instance.log_text


# ------------------------------------------------------------------------------------- errors
BAD = [
    ({"omega_q": math.nan}, "omega_q"),
    ({"bias_r": math.inf}, "bias_r"),
    ({"noise_rms_v": -1.0}, "noise_rms_v"),
    ({"noise_bandwidth": 0.0}, "noise_bandwidth"),
    ({"noise_bandwidth": -2.0}, "noise_bandwidth"),
    ({"noise_bandwidth": math.nan}, "noise_bandwidth"),
    ({"noise_components": 0}, "noise_components"),
    ({"noise_components": 10**7}, "noise_components"),
]


@pytest.mark.parametrize("parameters,culprit", BAD, ids=[f"{c}={v}" for (p, c) in BAD for v in p.values()])
def test_bad_parameter_gives_fmi2_error_naming_it_and_the_instance_stays_freeable(c_fmu_path, parameters, culprit):
    bad = StandaloneFmu(c_fmu_path, "bad")
    bad.set(parameters)
    bad.slave.setupExperiment(startTime=1.5)
    bad.slave.enterInitializationMode()
    with pytest.raises(FMICallException) as exc:
        bad.slave.exitInitializationMode()
    assert exc.value.status == FMI2_ERROR  # Error, not Fatal
    assert [status for status, _ in bad.messages if status != 0] == [FMI2_ERROR]  # 0: the logCalls trace
    text = bad.log_text
    assert f"parameter {culprit} = " in text and "'bad'" in text and "at t = 1.5 s" in text, text
    assert "fmi2ExitInitializationMode: initialization failed" in text
    with pytest.raises(FMICallException):  # the FMI error state: no stepping on
        bad.slave.doStep(1.5, H)
    bad.free()
    assert run(c_fmu_path, {}, 5, name="good")[-1].tolist() == list(core_model({})(4 * H + H))


def test_fixed_parameters_cannot_change_after_initialization(c_fmu_path):
    with StandaloneFmu(c_fmu_path, "fixed") as instance:
        instance.initialize()
        instance.step(H, 2)
        with pytest.raises(FMICallException):
            instance.set({"seed": 3})
        assert "parameter seed is fixed and cannot change after initialization" in instance.log_text


@pytest.mark.parametrize("point,what", [(0.03, "skipped"), (0.0, "repeated"), (10.0, "skipped")])
def test_a_skipped_or_repeated_communication_point_is_refused(c_fmu_path, point, what):
    with StandaloneFmu(c_fmu_path, what) as instance:
        instance.initialize()
        instance.slave.doStep(0.0, H)
        with pytest.raises(FMICallException) as exc:
            instance.slave.doStep(point, H)
        assert exc.value.status == FMI2_ERROR
        assert f"communication point {point!r} does not match this FMU's time 0.01" in instance.log_text
        assert f"'{what}' at t = 0.01 s: fmi2DoStep" in instance.log_text


def test_a_communication_point_is_accepted_within_a_few_ulps_only(c_fmu_path):
    with StandaloneFmu(c_fmu_path, "ulp") as instance:
        instance.initialize()
        instance.slave.doStep(0.0, 0.1)
        instance.slave.doStep(math.nextafter(0.1, 1.0), 0.1)  # rounding of t = n*h vs t_prev + h
        instance.slave.doStep(math.nextafter(0.2, 0.0), 0.1)
        assert all(status == 0 for status, _ in instance.messages), instance.log_text
    with StandaloneFmu(c_fmu_path, "drift") as instance:
        instance.initialize()
        instance.slave.doStep(0.0, 0.1)
        with pytest.raises(FMICallException):  # ~450 ulps: a master accumulating its own clock error
            instance.slave.doStep(0.1 * (1 + 1e-13), 0.1)


# ------------------------------------------------------------------------------------- instances
def test_two_instances_in_one_process_are_independent(c_fmu_path, tmp_path):
    unzip = extract(str(c_fmu_path), unzipdir=str(tmp_path / "shared"))  # one library for all instances
    a = StandaloneFmu(c_fmu_path, "a", unzip_dir=unzip)
    b = StandaloneFmu(c_fmu_path, "b", unzip_dir=unzip)
    try:
        a.initialize()
        b.initialize(NOISY)
        rows_a, rows_b = [a.get(OUTPUTS)], [b.get(OUTPUTS)]
        for k in range(1000):
            a.step(H)
            b.step(H)
            rows_a.append(a.get(OUTPUTS))
            rows_b.append(b.get(OUTPUTS))
            if k == 500:  # a third instance failing in the same library disturbs neither
                c = StandaloneFmu(c_fmu_path, "c", unzip_dir=unzip)
                c.set({"noise_components": -4})
                c.slave.enterInitializationMode()
                with pytest.raises(FMICallException):
                    c.slave.exitInitializationMode()
                c.free()
        a.free()  # freeing one leaves the other running
        for _ in range(1000):
            b.step(H)
            rows_b.append(b.get(OUTPUTS))
    finally:
        a.free()
        b.free()
    np.testing.assert_array_equal(np.array(rows_a), run(c_fmu_path, {}, 1000))
    np.testing.assert_array_equal(np.array(rows_b), run(c_fmu_path, NOISY, 2000))


# ------------------------------------------------------------------------------------- build
def test_build_is_byte_reproducible_and_skips_when_current(tmp_path, c_fmu_path, fmu_paths):
    for folder in ("a", "b"):  # the current Python twin beside it: only the C twin is built here
        (tmp_path / folder).mkdir()
        shutil.copy(fmu_paths["Disturbance"], tmp_path / folder)
    first, rebuilt = build_c_fmu(TWIN, tmp_path / "a", force=True)
    second, _ = build_c_fmu(TWIN, tmp_path / "b", force=True)
    assert rebuilt
    assert sha256(first) == sha256(second) == sha256(c_fmu_path)
    mtime = first.stat().st_mtime_ns
    again, rebuilt = build_c_fmu(TWIN, tmp_path / "a")
    assert not rebuilt and again.stat().st_mtime_ns == mtime
    second.write_bytes(b"not an FMU")  # a stale or broken archive is rebuilt
    assert build_c_fmu(TWIN, tmp_path / "b") == (second, True) and sha256(second) == sha256(c_fmu_path)


def test_archive_is_deterministic_and_its_sources_rebuild_the_binary(c_fmu_path, tmp_path):
    with zipfile.ZipFile(c_fmu_path) as zf:
        infos = zf.infolist()
        assert [i.filename for i in infos] == sorted(i.filename for i in infos)
        assert {i.filename for i in infos} - {"binaries/win64/DisturbanceC.dll"} == {  # the DLL: where MinGW is
            "binaries/linux64/DisturbanceC.so",
            "modelDescription.xml",
            BUILD_INFO,
            "sources/disturbance.c",
            "sources/fmi2_layer.c",
            "sources/fmu_layer.c",
            "sources/fmu_layer.h",
            "sources/fmu_table.c",
            "sources/fmu_table.h",
            "sources/internal.h",
            "sources/params.c",
            "sources/params.h",
        }
        assert all(i.date_time == ZIP_DATE for i in infos)
        assert zf.read("sources/disturbance.c") == C_SOURCE.read_bytes()
        zf.extractall(tmp_path)
        guid = read_model_description(str(c_fmu_path)).guid
        assert f'#define FMU_GUID "{guid}"' in zf.read("sources/fmu_table.h").decode()
    rebuilt = _compile(tmp_path / "sources", fmi_headers_dir(), "gcc", TWIN)
    assert rebuilt == (tmp_path / "binaries" / "linux64" / "DisturbanceC.so").read_bytes()


def test_a_missing_compiler_is_a_clear_build_error(tmp_path):
    with pytest.raises(BuildError, match=r"C compiler 'no-such-gcc' not found on PATH.*DisturbanceC"):
        build_c_fmu(TWIN, tmp_path, compiler="no-such-gcc")
    assert not (tmp_path / "DisturbanceC.fmu").exists()


# ------------------------------------------------------------------------------------- plain C host
def test_a_plain_c_host_runs_the_fmu_cleanly_and_under_valgrind(c_fmu_path, host, tmp_path):
    """The project's C host (fmus/c_fmu/host.c): a default and a noisy instance side by side for 1000 steps,
    FMU state saved, serialized and restored, the error paths; the numbers are the Python model's."""
    fmu = Unzipped.of(c_fmu_path, tmp_path)
    outputs = [str(fmu.variables[name].valueReference) for name in OUTPUTS]
    plan = [f"load {name} {fmu.folder} {fmu.model_identifier} {fmu.guid}" for name in ("a", "b")]
    plan += [fmu.set_line("b", name, value) for name, value in HOST_CHECK_NOISE.items()]
    plan += [f"record {name} {vr}" for name in ("a", "b") for vr in outputs]
    plan += ["init 0.0", f"run {H!r} 1000 jacobi", f"check-state b {H!r} 20 {' '.join(outputs)}"]
    bad = fmu.set_line("x", "noise_components", 0).split(maxsplit=2)[2]
    plan += [f"check-errors {fmu.folder} {fmu.model_identifier} {fmu.guid} {bad}", "free"]
    stdout, stderr = run_host(host, "\n".join(plan) + "\n", tmp_path, valgrind=have_valgrind())
    if have_valgrind():
        assert "ERROR SUMMARY: 0 errors" in stderr and "definitely lost" not in stderr
    assert "state b 6 values equal" in stdout and "errors DisturbanceC 5 logged" in stdout
    table = rows(stdout)
    assert table.shape == (1001, 13)
    models = {"a": core_model({}), "b": core_model(HOST_CHECK_NOISE)}
    for k, t in enumerate(table[:, 0]):
        own = 0.0 if k == 0 else (k - 1) * H + H  # the FMU's clock: the master's t_{k-1} plus h
        assert t == k * H
        assert table[k, 1:7].tolist() == pytest.approx(models["a"](own), abs=1e-12)
        assert table[k, 7:].tolist() == pytest.approx(models["b"](own), abs=1e-12)
