"""The build command and the built FMUs as archives: validation, ModelStructure, reproducibility, bundling."""

import hashlib
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmus.build import build_all, build_fmu, discover
from fmus.packaging import rewrite_entry

EXPECTED = {"AuvPlant", "Disturbance", "Reference"}  # no direct feedthrough
CONTROLLERS = {"DlismcController", "PidController", "DlpidController"}  # feedthrough by design


def test_every_fmu_validates_with_no_problems(fmu_paths):
    assert EXPECTED | CONTROLLERS <= set(fmu_paths)
    for name, path in fmu_paths.items():
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(str(path))
        assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == name
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_outputs_declare_no_direct_feedthrough(fmu_paths, name):
    # Plant: outputs depend on no input at the same instant; disturbance and reference have no inputs.
    md = read_model_description(str(fmu_paths[name]))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    for unknown in md.outputs:
        assert unknown.dependencies == [], unknown.variable.name
    # During initialization they may depend on parameters only, never on inputs.
    for unknown in md.initialUnknowns:
        assert all(d.causality == "parameter" for d in unknown.dependencies)


def test_start_values_round_trip_to_full_precision(fmu_paths):
    md = read_model_description(str(fmu_paths["Reference"]))
    omega = next(v for v in md.modelVariables if v.name == "x_d_omega")
    assert float(omega.start) == 0.07853981633974483  # 0.025*pi; 16 digits would not round-trip every value


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_build_is_reproducible_and_skips_what_is_current(tmp_path, fmu_paths):
    source = next(s for s in discover() if s.model_identifier == "Disturbance")
    first, rebuilt = build_fmu(source, tmp_path / "a", force=True)
    second, _ = build_fmu(source, tmp_path / "b", force=True)
    assert rebuilt
    assert sha256(first) == sha256(second) == sha256(fmu_paths["Disturbance"])
    mtime = first.stat().st_mtime_ns
    again, rebuilt = build_fmu(source, tmp_path / "a")
    assert not rebuilt and again.stat().st_mtime_ns == mtime


def test_bundled_modules_are_identical_across_fmus_and_slave_modules_unique(fmu_paths):
    bundles, slaves = [], []
    for path in fmu_paths.values():
        with zipfile.ZipFile(path) as zf:
            info = json.loads(zf.read("resources/auvcosim_build.json"))
            slaves.append(info["slave_module"])
            shared = {
                n: hashlib.sha256(zf.read(n)).hexdigest()
                for n in zf.namelist()
                if n.startswith(("resources/auv_core/", "resources/auvfmu.py", "resources/pythonfmu/"))
            }
            bundles.append(shared)
            assert zf.read("resources/slavemodule.txt").decode().strip() == info["slave_module"]
    assert all(b == bundles[0] for b in bundles) and bundles[0]
    assert len(set(slaves)) == len(slaves)


BLOCKER = textwrap.dedent(
    """
    import importlib.abc, importlib.machinery, sys, tempfile
    OURS = {"auv_core", "auvfmu", "orchestrator", "fmus"}
    class OnlyFromFmus(importlib.abc.MetaPathFinder):
        # Our packages may be imported only from an FMU's extracted resources folder.
        def find_spec(self, name, path, target=None):
            if name.split(".")[0] not in OURS or path is not None:
                return None
            for entry in sys.path:
                if entry.endswith("resources") and entry.startswith(tempfile.gettempdir()):
                    spec = importlib.machinery.PathFinder.find_spec(name, [entry])
                    if spec is not None:
                        return spec
            raise ModuleNotFoundError(f"{name} is blocked outside an FMU")
    sys.meta_path.insert(0, OnlyFromFmus())
    """
)

PLAIN_FMPY = BLOCKER + textwrap.dedent(
    """
    import sys
    from fmpy import read_model_description, extract
    from fmpy.fmi2 import FMU2Slave
    extracted = []
    outputs = {}
    for path in sys.argv[1:]:
        md = read_model_description(path)
        d = extract(path)
        extracted.append(str(d))
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="i")
        s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
        for n in range(10):
            s.doStep(n * 0.01, 0.01)
        out = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        outputs[md.modelName] = s.getReal(out)[0]
        s.terminate(); s.freeInstance()
    core = sys.modules["auv_core"].__file__
    assert any(core.startswith(d) for d in extracted), core
    assert "orchestrator" not in sys.modules and "fmus" not in sys.modules
    print(outputs)
    """
)


def test_fmus_run_in_a_plain_fmpy_process_that_cannot_import_our_package(fmu_paths, tmp_path):
    script = tmp_path / "plain.py"
    script.write_text(PLAIN_FMPY)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(
        [sys.executable, str(script), *map(str, fmu_paths.values())],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "AuvPlant" in proc.stdout


def test_a_stale_fmu_beside_a_current_one_in_one_process_is_refused(fmu_paths, tmp_path):
    # pythonfmu imports bundled modules by name: an FMU bundling different auv_core code than the one
    # already imported would silently run the other code. auvfmu refuses to instantiate instead.
    stale = rewrite_entry(
        fmu_paths["Disturbance"], tmp_path / "Stale.fmu", "resources/auv_core/__init__.py",
        lambda data: data + b"\n# a different build\n",
    )  # fmt: skip
    script = tmp_path / "mixed.py"
    script.write_text(
        textwrap.dedent(
            """
            import sys
            from fmpy import read_model_description, extract
            from fmpy.fmi2 import FMU2Slave
            def load(path):
                md = read_model_description(path)
                s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
                s.instantiate(loggingOn=True)
                return s
            load(sys.argv[1])
            try:
                load(sys.argv[2])
            except Exception as exc:
                print("refused:", exc)
            """
        )
    )
    proc = subprocess.run(
        [sys.executable, str(script), str(fmu_paths["AuvPlant"]), str(stale)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert "refused" in proc.stdout, proc.stdout + proc.stderr
    assert "already imported module 'auv_core'" in proc.stdout + proc.stderr


def test_build_all_lists_every_block(tmp_path):
    names = {s.model_identifier for s in discover()}
    assert EXPECTED | CONTROLLERS <= names
    assert {p.stem for p in build_all(tmp_path, log=None)} == names


MANY_INSTANCES = textwrap.dedent(
    """
    import json, sys
    from fmpy import read_model_description, extract
    from fmpy.fmi2 import FMU2Slave
    counts = {}
    for path in sys.argv[1:]:
        md = read_model_description(path)
        d = extract(path)
        module = None
        seen = []
        for k in range(40):
            s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=f"i{k}")
            s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
            s.doStep(0.0, 0.01); s.terminate(); s.freeInstance()
            module = module or next(m for n, m in sys.modules.items() if n.endswith("_fmu") and n not in counts)
            seen.append(sys.getrefcount(vars(module)))
        counts[module.__name__] = seen
    print(json.dumps(counts))
    """
)


def test_many_instances_of_each_fmu_in_one_process_keep_the_slave_module_alive(fmu_paths, tmp_path):
    # pythonfmu 0.7 releases a reference it never took to the slave module's globals at every
    # instantiation; auvfmu balances it. Without that, the module's dict is freed after a few instances.
    script = tmp_path / "many.py"
    script.write_text(MANY_INSTANCES)
    paths = [str(p) for name, p in sorted(fmu_paths.items()) if name != "DisturbanceC"]
    proc = subprocess.run([sys.executable, str(script), *paths], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(counts) == len(paths)
    for module, seen in counts.items():
        assert min(seen) >= seen[0], (module, seen)  # never falls: nothing is released that was not taken
