"""Study files, their samples and the results file of a sweep, without a cluster (fast)."""

from __future__ import annotations

import math
import shutil
import textwrap
from pathlib import Path

import pytest

from auv_cosim.metrics import flatten, run_metrics
from orchestrator.errors import CosimError
from orchestrator.execution import simulate
from orchestrator.sweeps import StudyError, load_study, read_rows
from orchestrator.sweeps.store import ResultsFile
from orchestrator.sweeps.worker import process_cache, run_sample

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"

BASE = """
[study]
name = "t"
analysis = "auv_cosim.metrics:TRACKING"
system = "@SYSTEMS@/dlismc.ssd"
preset = "tuned"
samples = 4
seed = 7
stop_time = 1.0
step = 0.01
metrics = ["position.iae", "phi.rmse"]

[grid]
"controller.alpha2_x" = [0.2, 0.3]

[random]
"disturbance.phase_u" = { distribution = "uniform", low = 0.0, high = 6.283185307179586 }
"disturbance.amplitude_v" = { distribution = "uniform", low = 0.5, high = 1.5, relative = true }
"controller.m0" = { distribution = "normal", mean = 1.0, std = 0.05, relative = true }
"""


@pytest.fixture(scope="session")
def systems(tmp_path_factory, fmu_paths) -> Path:
    """A private copy of systems/ and build/fmus: other work rebuilding the FMUs meanwhile cannot touch it."""
    root = tmp_path_factory.mktemp("snapshot")
    shutil.copytree(SYSTEMS, root / "systems")
    shutil.copytree(ROOT / "build" / "fmus", root / "build" / "fmus")
    return root / "systems"


@pytest.fixture
def write(systems):
    """write(folder, study text, file name): the study file, with @SYSTEMS@ the private copy of systems/."""

    def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).replace("@SYSTEMS@", str(systems)))
        return path

    return write


BAD = [
    # (what to replace in BASE, by what, texts the error must contain)
    ("[grid]", "[grids]", ['grids = {"controller.alpha2_x":[0.2,0.3]}', "unknown table"]),
    ("samples = 4", "samples = 0", ["study.samples = 0", "must be >= 1"]),
    ('"controller.alpha2_x" = [0.2, 0.3]', '"controller.alpha9_x" = [0.2, 0.3]',
     ['grid."controller.alpha9_x" = [0.2,0.3]', "DlismcController.fmu", "no variable 'alpha9_x'"]),
    ('"controller.alpha2_x" = [0.2, 0.3]', '"plant.x" = [0.2, 0.3]', ['grid."plant.x"', "not a settable parameter"]),
    ('"controller.alpha2_x" = [0.2, 0.3]', '"controller.alpha2_x" = [0.2, "fast"]',
     ["mixes values of different types"]),
    ('"controller.alpha2_x" = [0.2, 0.3]', '"ctrl.alpha2_x" = [0.2, 0.3]', ["has no component 'ctrl'"]),
    ('distribution = "normal"', 'distribution = "gaussian"',
     ['random."controller.m0".distribution = "gaussian"', "uniform, loguniform, normal, choice"]),
    ("low = 0.5, high = 1.5", "low = 1.5, high = 0.5", ['random."disturbance.amplitude_v"', "needs low < high"]),
    ("std = 0.05", "sd = 0.05", ['random."controller.m0".sd = 0.05', "not a parameter of a normal distribution"]),
    ('"phi.rmse"', '"phi.rmsd"', ['study.metrics = "phi.rmsd"', "unknown metric"]),
    ('preset = "tuned"', 'preset = "fast"', ['study.preset = "fast"', "dlismc_fast.ssv", "paper, tuned"]),
    ("dlismc.ssd", "nothere.ssd", ["study.system", "file not found"]),
    ("step = 0.01", "step = 1e-14", ["--max-steps"]),
    ("seed = 7", "", ["study.seed", "is required"]),
    ('preset = "tuned"', 'preset = "tuned"\nvalues = { "controller.anti_windup" = 1.0 }',
     ['study.values."controller.anti_windup" = 1.0', "is a Boolean parameter"]),
    ('"controller.alpha2_x" = [0.2, 0.3]', '"disturbance.phase_u" = [0.0, 1.0]',
     ['random."disturbance.phase_u"', "is varied in [grid] too"]),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "expected"), BAD, ids=[b[1].split("=")[0].strip() or "no seed" for b in BAD])
def test_study_errors_name_the_file_the_key_and_the_value(tmp_path, write, old, new, expected):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new))
    with pytest.raises(StudyError) as info:
        load_study(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for text in expected:
        assert text in message


def test_a_study_without_random_draws_cannot_ask_for_several(tmp_path, write):
    text = BASE[: BASE.index("[random]")]
    with pytest.raises(StudyError, match=r"study.samples = 4: is more than 1 but there is no \[random\] table"):
        load_study(write(tmp_path, text))
    assert load_study(write(tmp_path, text.replace("samples = 4", "samples = 1"))).n_samples == 2


def test_samples_are_a_function_of_the_seed_and_their_index_only(tmp_path, write):
    study = load_study(write(tmp_path, BASE))
    assert study.n_samples == 4 * 2
    longer = load_study(write(tmp_path, BASE.replace("samples = 4", "samples = 40"), "longer.toml"))
    random_lines = BASE[BASE.index("[random]") :].splitlines()
    shuffled = BASE[: BASE.index("[random]")] + "\n".join([random_lines[0], *reversed(random_lines[1:])]) + "\n"
    reordered = load_study(write(tmp_path, shuffled, "reordered.toml"))
    for i in range(study.n_samples):
        a, b, c = study.sample(i), longer.sample(i), reordered.sample(i)
        assert a.inputs == b.inputs == c.inputs and a.key == b.key == c.key
        # Layout: i = draw * n_points + point for one case; the grid point is the grid's entry
        assert (a.draw, a.point) == divmod(i, 2)
        assert a.inputs["controller.alpha2_x"] == (0.2, 0.3)[a.point]
    # The grid points of one draw share its random values (common random numbers), draws differ
    s0, s1, s2 = study.sample(0), study.sample(1), study.sample(2)
    assert s0.inputs["disturbance.phase_u"] == s1.inputs["disturbance.phase_u"] != s2.inputs["disturbance.phase_u"]
    assert s0.key != s1.key
    other_seed = load_study(write(tmp_path, BASE.replace("seed = 7", "seed = 8"), "seed8.toml"))
    assert other_seed.sample(0).inputs["disturbance.phase_u"] != s0.inputs["disturbance.phase_u"]
    # Relative draws multiply the nominal value: the Disturbance FMU's amplitude_v (9 N), the preset's m0
    amplitudes = [longer.sample(i).inputs["disturbance.amplitude_v"] for i in range(longer.n_samples)]
    assert 0.5 * 9.0 <= min(amplitudes) < 6.0 and 12.0 < max(amplitudes) <= 1.5 * 9.0
    masses = [longer.sample(i).inputs["controller.m0"] for i in range(0, longer.n_samples, 2)]
    assert abs(sum(masses) / len(masses) - 215.0) < 215.0 * 0.05
    assert all(0.0 <= longer.sample(i).inputs["disturbance.phase_u"] < 2 * math.pi for i in range(longer.n_samples))


def test_a_sample_key_changes_with_what_changes_the_run_only(tmp_path, write):
    keys = [s.key for s in load_study(write(tmp_path, BASE)).all_samples()]
    assert len(set(keys)) == len(keys)
    same = BASE.replace('name = "t"', 'name = "t"\ndescription = "words"')
    assert [s.key for s in load_study(write(tmp_path, same, "same.toml")).all_samples()] == keys
    for old, new in (("stop_time = 1.0", "stop_time = 2.0"), ('preset = "tuned"', 'preset = "paper"'),
                     ('"phi.rmse"', '"phi.rmse", "x.iae"')):  # fmt: skip
        changed = load_study(write(tmp_path, BASE.replace(old, new), "changed.toml"))
        assert not set(s.key for s in changed.all_samples()) & set(keys), new


def test_the_robustness_study_is_the_papers_claim(fmu_paths):
    study = load_study(ROOT / "studies" / "robustness.toml")
    assert study.n_samples == 600 and study.samples == 200
    assert [(c.name, c.system_path.name, c.preset) for c in study.cases] == [
        ("DLISMC", "dlismc.ssd", "tuned"), ("PID", "pid.ssd", "paper"), ("DLPID", "dlpid.ssd", "tuned")]  # fmt: skip
    assert {"position.iae", "phi.rmse"} <= set(study.metrics) and study.plot_metrics == ["position.iae", "phi.rmse"]
    paper = dict(zip("uvwpqr", (10.0, 9.0, 3.0, 4.0, 2.0, 6.0), strict=True))
    for i in range(0, 600, 7):
        sample = study.sample(i)
        for axis, amplitude in paper.items():
            assert 0.5 * amplitude <= sample.inputs[f"disturbance.amplitude_{axis}"] <= 1.5 * amplitude
            assert 0.0 <= sample.inputs[f"disturbance.phase_{axis}"] < 2 * math.pi
        assert sample.inputs == study.sample(i - i % 3).inputs  # the three controllers meet the same realisation
    case = study.cases[1]
    assert case.overrides["reference.scene"].value == 1 and case.overrides["controller.Kp_x"].value == 435.0


COLUMNS = {"sample": "int", "case": "str", "key": "str", "status": "str", "error": "str", "a.b": "float",
           "n.m": "int", "flag.f": "bool", "position.iae": "float"}  # fmt: skip


def _rows():
    return [
        {"sample": 0, "case": "A", "key": "k0", "status": "completed", "error": None, "a.b": 0.1 + 0.2, "n.m": 3,
         "flag.f": True, "position.iae": 1 / 3},
        {"sample": 1, "case": "A", "key": "k1", "status": "failed", "error": "line one\nline two", "a.b": -0.0,
         "n.m": 4, "flag.f": False, "position.iae": None},
        {"sample": 2, "case": "B", "key": "k2", "status": "error", "error": "a bug", "a.b": 1e-300, "n.m": 5,
         "flag.f": True, "position.iae": None},
        {"sample": 3, "case": "B", "key": "k3", "status": "completed", "error": None, "a.b": 2.5, "n.m": 6,
         "flag.f": False, "position.iae": math.nan},
    ]  # fmt: skip


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_results_file_survives_a_kill_and_resume_keeps_only_the_samples_done(tmp_path, suffix):
    out = tmp_path / f"r{suffix}"
    keys = {0: "k0", 1: "k1", 2: "k2", 3: "k3-now-different", 4: "k4"}
    store, done = ResultsFile.open(out, COLUMNS, {"name": "t"}, keys, flush_rows=2, flush_seconds=1e9)
    assert done == {}
    for row in _rows():
        store.write(row)
    store.flush()
    if suffix == ".csv":  # every row is flushed as it is written: a kill can only cut the line being written
        store._file.close()
        with open(out, "a") as f:
            f.write("4,A,k4,compl")
    else:  # a batch is written at once: a kill loses the batch not yet flushed, or leaves a torn temporary file
        store.write({**_rows()[0], "sample": 4, "key": "k4"})
        (out / ".part-000099.tmp").write_bytes(b"PAR1 torn")
    store._lock.release()  # the kill ends the process, and its lock on the results with it
    _, rows = read_rows(out)
    assert [r["sample"] for r in rows] == [0, 1, 2, 3]
    assert rows[0]["a.b"] == 0.1 + 0.2 and rows[0]["position.iae"] == 1 / 3 and rows[0]["flag.f"] is True
    assert rows[1]["position.iae"] is None and math.copysign(1, rows[1]["a.b"]) == -1.0 and rows[2]["a.b"] == 1e-300
    assert math.isnan(rows[3]["position.iae"]) and rows[1]["n.m"] == 4
    assert "line one" in rows[1]["error"] and "line two" in rows[1]["error"]

    with pytest.raises(StudyError, match="--resume to go on from them, --force to start afresh"):
        ResultsFile.open(out, COLUMNS, {"name": "t"}, keys)
    with pytest.raises(StudyError, match="columns"):
        ResultsFile.open(out, {**COLUMNS, "x.iae": "float"}, {"name": "t"}, keys, resume=True)
    # Done: completed or failed with the study's current key; sample 2 (error) and 3 (stale key) run again
    store, done = ResultsFile.open(out, COLUMNS, {"name": "t"}, keys, resume=True)
    assert sorted(done) == [0, 1]
    _, rows = read_rows(out)
    assert [r["sample"] for r in rows] == [0, 1]  # compacted: the rows that will run again are gone
    store.write({**_rows()[3], "key": "k3-now-different"})
    store.close({"ran": 1})
    meta, rows = read_rows(out)
    assert [r["sample"] for r in rows] == [0, 1, 3] and meta["sessions"] == [{"ran": 1}]
    if suffix == ".parquet":
        assert not list(out.glob("*.tmp")) or all(p.name.startswith(".") for p in out.glob("*.tmp"))

    store, done = ResultsFile.open(out, COLUMNS, {"name": "t"}, keys, force=True)
    store.close()
    assert read_rows(out)[1] == []


def test_a_sample_whose_fmu_changed_under_the_sweep_is_an_error_row_to_rerun_not_a_failed_one(tmp_path, write):
    import dataclasses

    study = load_study(write(tmp_path, BASE.replace("samples = 4", "samples = 1")))
    task = study.task(study.sample(0))
    changed = dataclasses.replace(task, fmus={path: "0" * 64 for path in task.fmus})  # not the content hashed
    row = run_sample(changed)
    assert row["status"] == "error" and "sha256" in row["error"] and "resume" in row["error"]
    assert row["position.iae"] is None


def test_a_sample_rejected_by_the_fmu_is_a_failed_row_and_a_good_one_matches_a_direct_run(tmp_path, write, systems):
    text = BASE.replace('"controller.alpha2_x" = [0.2, 0.3]', '"plant.m0" = [-1.0, 215.0]')
    study = load_study(write(tmp_path, text.replace("samples = 4", "samples = 1")))
    bad, good = study.all_samples()
    before = process_cache().stats()
    failed = run_sample(study.task(bad))
    assert failed["status"] == "failed" and failed["position.iae"] is None
    assert "component 'plant'" in failed["error"] and "m0 = -1.0 must be > 0" in failed["error"]
    completed = run_sample(study.task(good))
    assert completed["status"] == "completed", completed["error"]
    after = process_cache().stats()
    assert after["tasks"] - before["tasks"] == 2
    assert after["extractions"] - before["extractions"] <= 4  # each FMU extracted at most once for both runs

    parameters = {name: v.value for name, v in study.task(good).overrides.items()}
    results = simulate(systems / "dlismc.ssd", stop_time=1.0, step_size=0.01, parameters=parameters)
    direct = flatten(run_metrics(results))
    assert completed["position.iae"] == direct["position.iae"] and completed["phi.rmse"] == direct["phi.rmse"]


def test_study_error_is_a_cosim_error_the_cli_reports(tmp_path, write, capsys):
    from auv_cosim.cli import main

    path = write(tmp_path, BASE.replace('"phi.rmse"', '"phi.rmsd"'))
    assert issubclass(StudyError, CosimError)
    assert main(["sweep", str(path), "--no-build", "--out", str(tmp_path / "r.csv")]) == 1
    assert f'auv-cosim sweep: error: {path}: study.metrics = "phi.rmsd"' in capsys.readouterr().err
    assert not (tmp_path / "r.csv").exists()
