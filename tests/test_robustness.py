"""Interoperability and robustness: a C FMU swapped in, hostile archives, faults, a stuck doStep, and random
mutations of a system file."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hostile import (
    claims_huge_size,
    encrypted,
    hostile_system,
    rewrite,
    with_bad_crc,
    with_method,
    with_symlink,
    zip_bomb,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from systems_for_tests import loop_system

from orchestrator.errors import CosimError, FmuCallError, FmuLoadError, StepTimeoutError, SystemFileError
from orchestrator.execution import EXIT_STUCK, Execution, RunSettings, simulate
from orchestrator.observers import output_observers
from orchestrator.ssp import read_ssd

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"


def recorded_times(out: Path) -> list[float]:
    return [float(line.split(",")[0]) for line in (out / "results.csv").read_text().splitlines()[1:]]


# ------------------------------------------------------------------------------------- the C FMU swap
def test_the_c_disturbance_swapped_in_by_its_source_gives_the_same_trajectory(tmp_path, fmu_paths, c_fmus):
    python_ssd = SYSTEMS / "dlismc.ssd"
    c_ssd = tmp_path / "dlismc_c.ssd"  # in the test's folder (never in the repository), its sources made absolute
    text = python_ssd.read_text()
    assert text.count('source="../build/fmus/Disturbance.fmu"') == 1
    text = text.replace('source="../build/fmus/Disturbance.fmu"', 'source="../build/fmus/DisturbanceC.fmu"')
    c_ssd.write_text(
        text.replace('source="../', f'source="{ROOT}/').replace('source="parameters/', f'source="{SYSTEMS}/parameters/')
    )
    runs = [simulate(path, record=["plant.*", "disturbance.*"]) for path in (python_ssd, c_ssd)]
    info = Execution(c_ssd)
    info.load()
    assert info.archives["disturbance"].model_identifier == "DisturbanceC"
    info.close()
    py, c = runs
    assert len(py) == len(c) == 10001
    for name in ("plant.x", "plant.y", "plant.z", "plant.phi", "plant.theta", "plant.psi", "disturbance.tau_d_u"):
        assert np.max(np.abs(py[name] - c[name])) <= 1e-9, name


# -------------------------------------------------------------------------------------- hostile archives
def hostile_archives(tmp: Path, good: Path) -> dict[str, tuple[Path, str]]:
    md = zipfile.ZipFile(good).read("modelDescription.xml")
    text = tmp / "text.fmu"
    text.write_text("not an FMU")
    schema_invalid = md.replace(b'fmiVersion="2.0"', b'fmiVersion="2.0" bogus="1"')
    evil = md.replace(b'modelIdentifier="MasterTestGain"', b'modelIdentifier="../../../../tmp/Evil"')
    slip, absolute = {"resources/../../evil.txt": b"x"}, {"/tmp/auvcosim_evil.txt": b"x"}
    return {
        "zip-slip": (rewrite(good, tmp / "slip.fmu", add=slip), "escapes the extraction folder"),
        "absolute": (rewrite(good, tmp / "abs.fmu", add=absolute), "escapes the extraction folder"),
        "symlink": (with_symlink(good, tmp / "link.fmu", "resources/link", "/etc/passwd"), "symbolic link"),
        "not-a-zip": (text, "not a zip archive"),
        "no-model-description": (rewrite(good, tmp / "nomd.fmu", drop="modelDescription.xml"), "no modelDescription"),
        "malformed-md": (rewrite(good, tmp / "bad.fmu", replace={"modelDescription.xml": md[:200]}), "invalid model"),
        "schema-invalid-md": (rewrite(good, tmp / "inv.fmu", replace={"modelDescription.xml": schema_invalid}),
                              "invalid modelDescription.xml"),
        "no-binary": (rewrite(good, tmp / "nobin.fmu", drop="binaries/"), "no binary for this platform"),
        "zip-bomb": (zip_bomb(good, tmp / "bomb.fmu"), "compression ratio"),
        "huge-claim": (claims_huge_size(good, tmp / "huge.fmu"), "would extract to"),
        "bad-crc": (with_bad_crc(good, tmp / "crc.fmu"), "damaged archive: Bad CRC-32"),
        "unknown-method": (with_method(good, tmp / "method.fmu", 99), "uses compression method 99"),
        "lzma": (with_method(good, tmp / "lzma.fmu", zipfile.ZIP_LZMA), "uses compression method 14"),
        "encrypted": (encrypted(good, tmp / "enc.fmu"), "'modelDescription.xml' is encrypted"),
        "file-folder-clash": (rewrite(good, tmp / "clash.fmu", add={"resources/a": b"x", "resources/a/b": b"y"}),
                              "'resources/a' is both a file and a folder"),
        "evil-identifier": (rewrite(good, tmp / "evil.fmu", drop="binaries/", replace={"modelDescription.xml": evil}),
                            "is not a plain file name"),
    }  # fmt: skip


@pytest.mark.parametrize(
    "kind",
    ["zip-slip", "absolute", "symlink", "not-a-zip", "no-model-description", "malformed-md", "schema-invalid-md",
     "no-binary", "zip-bomb", "huge-claim", "bad-crc", "unknown-method", "lzma", "encrypted", "file-folder-clash",
     "evil-identifier"],
)  # fmt: skip
def test_a_hostile_archive_is_refused_before_extraction_and_nothing_is_left(tmp_path, blocks, kind, monkeypatch):
    archives = hostile_archives(tmp_path, blocks["MasterTestGain"])
    bad, message = archives[kind]
    system = loop_system(tmp_path / "loop.ssd", blocks)
    system.write_text(system.read_text().replace(str(blocks["MasterTestGain"]), str(bad)))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = tmp_path / "out"
    with pytest.raises(FmuLoadError) as info:
        Execution(system, observers=output_observers(out)).run()
    assert message in str(info.value) and str(bad) in str(info.value) and info.value.component == "gain1"
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
    assert list(scratch.iterdir()) == []  # every extraction folder removed, the refused one never filled
    assert not (tmp_path / "evil.txt").exists() and not Path("/tmp/auvcosim_evil.txt").exists()


def test_extraction_folders_are_removed_when_a_run_fails(tmp_path, blocks, monkeypatch):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    path = loop_system(tmp_path / "loop.ssd", blocks, integrator={"fail_at": 0.35})
    with pytest.raises(FmuCallError):
        Execution(path).run()
    assert list(scratch.iterdir()) == []


# ---------------------------------------------------------------------------------------------- faults
def test_a_discarded_step_is_retried_in_smaller_steps_from_a_rolled_back_state(tmp_path, blocks):
    a, h = 0.5, 0.1
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-a,), stop=3.0, step=h,
                       integrator={"discard_at": 1.45, "max_step": 0.03}, integrator_fmu="CIntegrator")  # fmt: skip
    settings = RunSettings(checkpoint_every=7, record=("integrator.x",))
    execution = Execution(path, settings, observers=output_observers(tmp_path / "out"))
    execution.run()
    # Every step ending after 1.45 s is refused at h: each is rolled back and done in 4 sub-steps.
    assert [r["sub_steps"] for r in execution.retries] == [4] * 16
    assert [r["time"] for r in execution.retries] == pytest.approx([1.4 + 0.1 * k for k in range(16)])
    # With the gain sampled at each sub-step: x <- x (1 - a h/4)^4 there, x <- x (1 - a h) before.
    x = [1.0]
    for n in range(30):
        if n < 14:
            x.append(x[-1] + h * (-a * x[-1]))
        else:
            v = x[-1]
            for _ in range(4):
                v = v + (h / 4) * (-a * v)
            x.append(v)
    got = [float(line.split(",")[1]) for line in (tmp_path / "out" / "results.csv").read_text().splitlines()[1:]]
    assert got[:15] == x[:15]
    np.testing.assert_allclose(got, x, rtol=1e-15)
    assert len(json.loads((tmp_path / "out" / "run.json").read_text())["retries"]) == 16


def test_a_discard_that_persists_stops_cleanly_after_the_halvings(tmp_path, blocks):
    path = loop_system(
        tmp_path / "loop.ssd", blocks, integrator={"discard_at": 0.45, "max_step": 0.0}, integrator_fmu="CIntegrator"
    )
    out = tmp_path / "out"
    with pytest.raises(FmuCallError) as info:
        Execution(path, RunSettings(max_halvings=2), observers=output_observers(out)).run()
    assert "even in 4 sub-steps" in str(info.value) and info.value.component == "integrator"
    assert recorded_times(out) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])


def test_a_discard_from_an_fmu_that_cannot_roll_back_stops_cleanly(tmp_path, hostile):
    out = tmp_path / "out"
    execution = Execution(hostile_system(tmp_path / "h.ssd", hostile, mode=3), observers=output_observers(out))
    with pytest.raises(FmuCallError) as info:
        execution.run()
    assert "cannot be retried: h cannot get and set its FMU state" in str(info.value)
    assert info.value.time == pytest.approx(0.2) and "deliberate fmi2Discard" in str(info.value)
    assert recorded_times(out) == pytest.approx([0.0, 0.1, 0.2])
    assert execution.instances["h"].freed and not execution.instances["h"].fatal


@pytest.mark.parametrize("mode,status,freed", [(1, 3, True), (2, 4, False)], ids=["error", "fatal"])
def test_error_and_fatal_stop_the_run_and_free_what_may_be_freed(tmp_path, hostile, mode, status, freed):
    out = tmp_path / "out"
    system = hostile_system(tmp_path / "h.ssd", hostile, mode=mode)
    execution = Execution(system, observers=output_observers(out))
    with pytest.raises(FmuCallError) as info:
        execution.run()
    assert info.value.status == status and info.value.component == "h" and info.value.time == pytest.approx(0.2)
    assert "deliberate" in str(info.value)
    assert recorded_times(out) == pytest.approx([0.0, 0.1, 0.2])
    inst = execution.instances["h"]
    assert inst.fatal is (not freed)  # after Fatal nothing more may be called, fmi2FreeInstance included
    info_json = json.loads((out / "run.json").read_text())
    assert info_json["status"] == "failed" and info_json["error"]["type"] == "FmuCallError"


def test_a_doStep_busy_in_python_past_the_limit_is_interrupted(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, integrator={"hang_at": 0.45})
    out = tmp_path / "out"
    execution = Execution(path, RunSettings(step_timeout=0.5), observers=output_observers(out))
    with pytest.raises(StepTimeoutError) as info:
        execution.run()
    assert info.value.component == "integrator" and info.value.time == pytest.approx(0.4)
    assert recorded_times(out) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert json.loads((out / "run.json").read_text())["error"]["type"] == "StepTimeoutError"


def test_a_doStep_stuck_in_native_code_ends_the_process_with_results_saved(tmp_path, hostile):
    system = hostile_system(tmp_path / "h.ssd", hostile, mode=4, trigger=0.55)
    out = tmp_path / "out"
    cli = Path(sys.executable).parent / "auv-cosim"
    proc = subprocess.run(
        [str(cli), "run", str(system), "--no-build", "--no-progress", "--step-timeout", "0.5", "--out", str(out)],
        capture_output=True, text=True, timeout=60, env={**os.environ, "TMPDIR": str(tmp_path)},
    )  # fmt: skip
    assert proc.returncode == EXIT_STUCK, proc.stderr
    assert "did not return within the wall-clock limit of 0.5 s" in proc.stderr and "component 'h'" in proc.stderr
    assert recorded_times(out) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["type"] == "StepTimeoutError"
    assert not list(tmp_path.glob("auvcosim_fmu_*"))


def test_a_nan_output_of_a_c_fmu_stops_the_run(tmp_path, hostile):
    out = tmp_path / "out"
    with pytest.raises(CosimError) as info:
        Execution(hostile_system(tmp_path / "h.ssd", hostile, mode=5), observers=output_observers(out)).run()
    assert (info.value.component, info.value.variable) == ("h", "y") and info.value.time == pytest.approx(0.3)


# ---------------------------------------------------------------------------------- system-file fuzzing
VALID = (SYSTEMS / "pid.ssd").read_text()


def mutate(text: str, edits: list[tuple[int, int, str]]) -> str:
    for kind, position, insert in edits:
        at = position % (len(text) + 1)
        if kind == 0:  # delete a run of characters
            text = text[:at] + text[at + len(insert) + 1 :]
        elif kind == 1:  # insert characters
            text = text[:at] + insert + text[at:]
        else:  # overwrite characters
            text = text[:at] + insert + text[at + len(insert) :]
    return text


XML_BITS = st.sampled_from(['"', "<", ">", "/", "=", " ", "ssd:", "ssv:", "Connection", "Component", "name",
                            "source", "startElement", "plant", "controller", "x", "1e9", "-", "\x00", "é", "&", ";",
                            "\n"])  # fmt: skip


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, 2), st.integers(0, 10**6), st.lists(XML_BITS, max_size=3).map("".join)),
                      min_size=1, max_size=6))  # fmt: skip
def test_random_mutations_of_a_system_file_fail_only_with_our_error(tmp_path_factory, edits):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "parameters").mkdir()
    for ssv in (SYSTEMS / "parameters").glob("*.ssv"):
        (folder / "parameters" / ssv.name).write_bytes(ssv.read_bytes())
    path = folder / "mutant.ssd"
    path.write_text(mutate(VALID, edits), encoding="utf-8", errors="surrogatepass")
    try:  # the property: the reader accepts the file or says what is wrong with it, nothing else
        read_ssd(path)
    except SystemFileError as exc:
        assert str(path) in str(exc) or "parameters" in str(exc)


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=400))
def test_arbitrary_bytes_as_a_system_file_fail_only_with_our_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("bytes") / "junk.ssd"
    path.write_bytes(data)
    with pytest.raises(SystemFileError):
        read_ssd(path)


def test_validate_accepts_a_foreign_c_fmu_and_flags_hostile_archives(tmp_path, hostile, blocks, capsys):
    from auv_cosim.cli import main

    assert main(["validate", str(hostile)]) == 0
    assert f"ok: {hostile}" in capsys.readouterr().out
    archives = hostile_archives(tmp_path, blocks["MasterTestGain"])
    kinds = ("zip-slip", "no-binary", "schema-invalid-md", "bad-crc", "encrypted", "file-folder-clash",
             "evil-identifier")  # fmt: skip
    bad = [archives[k][0] for k in kinds]
    assert main(["validate", *map(str, bad), str(hostile)]) == 1  # every file reported, not only the first
    out = capsys.readouterr().out
    assert out.count("PROBLEMS:") == len(kinds) and f"{len(kinds)} with problems" in out and f"ok: {hostile}" in out
    for kind in kinds:
        assert archives[kind][1] in out, kind
