"""SSP that other tools read as we do: declared connectors, the exported .ssp archive, running an archive as
untrusted input, and the same trajectory in libcosim and Ecos (and what FMPy's simulate_ssp does instead)."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from ssp_engines import ecos_rows, libcosim_series
from systems_for_tests import loop_system

from auv_cosim.scenarios import Scenario
from orchestrator.errors import CosimError, FmuLoadError, SystemFileError
from orchestrator.execution import simulate
from orchestrator.ssp import NS, read_ssd, read_ssv
from orchestrator.ssp_archive import SYSTEM_FILE, SspArchive, export_ssp, fmu_connectors

A, H = 0.5, 0.1


def connected_loop(path: Path, blocks, **kw) -> Path:
    """The integrator-gain loop of tests/systems_for_tests with every component's connectors declared."""
    return loop_system(path, blocks, declare_connectors=True, **kw)


# ------------------------------------------------------------------------------------ declared connectors
@pytest.mark.parametrize(
    "edit, message, component",
    [
        (
            ('<ssd:Connector name="u" kind="input">', '<ssd:Connector name="u" kind="output">'),
            "declared of kind 'output' but the FMU variable has causality 'input'",
            "integrator",
        ),
        (
            (
                '<ssd:Connector name="k" kind="parameter">\n            <ssc:Real/>',
                '<ssd:Connector name="k" kind="parameter">\n            <ssc:Integer/>',
            ),
            "declared Integer",
            "gain1",
        ),
        (
            ('<ssd:Connector name="y" kind="output">', '<ssd:Connector name="yy" kind="output">'),
            "declares its connectors, but not 'y'",
            "gain1",
        ),
    ],
)
def test_declared_connectors_are_checked_against_the_fmu(tmp_path, blocks, edit, message, component):
    path = connected_loop(tmp_path / "loop.ssd", blocks, gains=(-A,))
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(SystemFileError, match=message) as info:
        simulate(path)
    assert info.value.component == component


def test_a_system_with_declared_connectors_runs_as_one_without(tmp_path, blocks):
    plain = simulate(loop_system(tmp_path / "plain.ssd", blocks, gains=(-A,)))
    declared = simulate(connected_loop(tmp_path / "declared.ssd", blocks, gains=(-A,)))
    assert plain.dtype == declared.dtype and np.array_equal(plain["integrator.x"], declared["integrator.x"])


# ------------------------------------------------------------------------------------------- the archive
def test_export_writes_a_standard_archive_that_run_reads_back(tmp_path, blocks):
    from auv_cosim.cli import main

    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,))
    extra = tmp_path / "k.ssv"
    extra.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet version="1.0" name="k" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"><ssv:Parameters>'
        '<ssv:Parameter name="gain1.k"><ssv:Real value="-0.25"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>'
    )
    ssp = tmp_path / "loop.ssp"
    assert main(["export", str(path), "-o", str(ssp), "-p", str(extra), "--set", "integrator.x0=2.0",
                 "--set-name", "mine"]) == 0  # fmt: skip
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
        root = zf.read(SYSTEM_FILE)
        sets = {n: zf.read(n) for n in names if n.endswith(".ssv")}
    fmus = {Path(blocks["MasterTestIntegrator"]).name, Path(blocks["MasterTestGain"]).name}
    assert names == {SYSTEM_FILE, *(f"resources/{f}" for f in fmus), "resources/integrator.ssv", "resources/gain1.ssv"}
    from lxml import etree

    tree = etree.fromstring(root)
    assert tree.find("ssd:System/ssd:ParameterBindings", NS) is None  # values at the components, where tools look
    for component in tree.iterfind(".//ssd:Component", NS):
        assert component.get("source").startswith("resources/")
        assert component.find("ssd:ParameterBindings/ssd:ParameterBinding", NS).get("source") == (
            f"resources/{component.get('name')}.ssv"
        )
        assert component.find("ssd:Connectors/ssd:Connector", NS) is not None
    for text in sets.values():
        assert b'name="mine"' in text  # one name for every component's set (Ecos: --parameterSet mine)
    gain = read_ssv_bytes(tmp_path, sets["resources/gain1.ssv"])
    assert gain["k"].value == -0.25 and gain["count_in"].value == 0

    out = tmp_path / "out"
    assert main(["run", str(ssp), "--out", str(out), "--no-progress", "--inline-csv"]) == 0
    direct = simulate(path, parameters={"gain1.k": -0.25, "integrator.x0": 2.0}, record=["integrator.x"])
    got = [float(line.split(",")[1]) for line in (out / "results.csv").read_text().splitlines()[1:]]
    assert got == list(direct["integrator.x"])
    assert not list(tmp_path.glob("auvcosim_ssp_*"))


def read_ssv_bytes(tmp_path: Path, data: bytes):
    path = tmp_path / "read.ssv"
    path.write_bytes(data)
    return read_ssv(path)


@pytest.mark.parametrize("kind", ["escaping entry", "no system file", "fmu outside", "absolute fmu", "not a zip"])
def test_an_ssp_archive_is_checked_as_untrusted_input(tmp_path, blocks, kind):
    path = connected_loop(tmp_path / "loop.ssd", blocks, gains=(-A,))
    good = export_ssp(path, tmp_path / "good.ssp")
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == SYSTEM_FILE:
                if kind == "no system file":
                    continue
                if kind == "fmu outside":
                    data = data.replace(b'source="resources/', b'source="../', 1)
                if kind == "absolute fmu":
                    data = data.replace(b'source="resources/MasterTestGain.fmu"',
                                        f'source="{blocks["MasterTestGain"]}"'.encode(), 1)  # fmt: skip
            zout.writestr(item, data)
        if kind == "escaping entry":
            zout.writestr("../evil.txt", b"x")
    if kind == "not a zip":
        bad.write_bytes(b"not a zip at all")
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    expected = {"escaping entry": "escapes the extraction folder", "no system file": "has no SystemStructure.ssd",
                "fmu outside": "outside the archive", "absolute fmu": "outside the archive",
                "not a zip": "not an SSP archive"}[kind]  # fmt: skip
    with pytest.raises((FmuLoadError, SystemFileError), match=expected):
        SspArchive(bad, workdir=scratch)
    assert list(scratch.iterdir()) == []  # nothing left behind
    assert not (tmp_path / "evil.txt").exists()


# ------------------------------------------------------------------------------ other tools, same result
@pytest.fixture(scope="module")
def tuned_archive(fmu_paths, tmp_path_factory):
    """The tuned DLISMC system (Scene 1) exported, and the master's Jacobi run of it over 20 s."""
    tmp = tmp_path_factory.mktemp("tuned")
    scenario = Scenario(1, "dlismc", "tuned")
    ssp = export_ssp(scenario.system(), tmp / "dlismc_tuned.ssp", scenario.parameter_sets(), set_name="tuned")
    ours = simulate(ssp_system(ssp, tmp / "ours"), stop_time=20.0, algorithm="jacobi",
                    record=["plant.*", "controller.tau_*"])  # fmt: skip
    return ssp, ours, tmp


def ssp_system(ssp: Path, folder: Path) -> Path:
    """The archive's system file, extracted (as libcosim's from_ssp_file wants a folder)."""
    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(folder)
    return folder / SYSTEM_FILE


OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


def test_libcosim_runs_the_exported_archive_with_the_masters_jacobi_trajectory(tuned_archive):
    pytest.importorskip("libcosimpy")
    ssp, ours, tmp = tuned_archive
    folder = tmp / "libcosim"
    ssp_system(ssp, folder)
    watched = [("plant", n) for n in OUTPUTS] + [("controller", f"tau_{a}") for a in "uvwpqr"]
    for (component, name), (times, values) in libcosim_series(folder, watched, 20.0, 2001).items():
        rows = np.rint(times / 1e7).astype(int)  # libcosim's times are int64 nanoseconds
        assert len(rows) >= 2000 and rows[-1] >= 1999
        np.testing.assert_allclose(values, ours[f"{component}.{name}"][rows], rtol=0, atol=1e-9,
                                   err_msg=f"{component}.{name}")  # fmt: skip


def _ecos():
    try:
        import ecospy
    except OSError as exc:  # its native library needs libtbb12 (`make test` installs it where it can)
        pytest.skip(f"Ecos cannot load: {exc}")
    except ImportError:
        pytest.skip("ecospy is not installed")
    return ecospy


def test_ecos_runs_the_exported_archive_with_the_masters_jacobi_trajectory(tuned_archive):
    _ecos()
    ssp, ours, _ = tuned_archive
    # The plant's outputs only: a feedthrough output read back from Ecos (the controller's tau) reflects the
    # inputs Ecos has just set, not the value it passed on (the README says more).
    names = [f"plant::{n}" for n in OUTPUTS]
    rows, clock = ecos_rows(ssp, names, 2000, 0.01, parameter_set="tuned")  # raises if Ecos does not initialize
    assert clock == pytest.approx(20.0, abs=1e-9)
    for k, name in enumerate(names):
        np.testing.assert_allclose(rows[:, k], ours[name.replace("::", ".")], rtol=0, atol=1e-9, err_msg=name)


def test_fmpy_simulate_ssp_starts_without_an_initial_exchange_and_records_each_step_at_its_start(tmp_path, blocks):
    # What the README says of FMPy's simulate_ssp, exactly, on the loop x' = u, u = k x: it applies no parameter
    # binding of the archive (only its parameter_set argument), starts every connection at 0.0 (no exchange
    # before the first step), steps Jacobi-wise, and labels the values after the step from t with t. Its x is
    # then ours (Jacobi) one row late: x_fmpy(t_n) = x_ours(t_(n-1)).
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=3.0, algorithm="jacobi")
    ours = simulate(path, record=["integrator.x"])["integrator.x"]
    ssp = export_ssp(connected_loop(path, blocks, gains=(-A,), stop=3.0, algorithm="jacobi"), tmp_path / "loop.ssp")
    given = ParameterSet(parameters=[Parameter(name="gain1.k", type="Real", value=-A)])
    fmpy = simulate_ssp(str(ssp), stop_time=3.0, step_size=H, parameter_set=given)
    assert len(fmpy) == 30 and fmpy["time"][0] == 0.0
    assert fmpy["integrator.x"][0] == 1.0
    np.testing.assert_array_equal(fmpy["integrator.x"][1:], ours[:29])


def test_the_committed_systems_declare_the_connectors_of_their_fmus(fmu_paths):
    from auv_cosim.project import SYSTEMS_DIR

    for path in sorted(SYSTEMS_DIR.glob("**/*.ssd")):
        system = read_ssd(path)
        for name, component in system.components.items():
            declared = [(c.name, c.kind, c.type) for c in component.connectors.values()]
            assert declared == fmu_connectors(component.source), f"{path}: {name}: run `auv-cosim systems --refresh`"


def test_export_refuses_a_parameter_of_no_component(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,))
    with pytest.raises(CosimError, match="names no component"):
        export_ssp(path, tmp_path / "x.ssp", parameters={"nobody.k": 1.0})
    shutil.rmtree(tmp_path / "x.ssp", ignore_errors=True)
