"""FMUs as other tools export them (issue 22): archives with an entry packed twice, Modelica-style names
(``x[1]``, ``der(x)``) taken literally, the tolerance passed to the FMU. Every FMU here is built by the
suite (the probe FMU of tests/probe.py, rewritten by the test where an archive needs a slip)."""

from __future__ import annotations

import json
import zipfile

import pytest

from auv_cosim.cli import main as cli_main
from orchestrator.errors import FmuLoadError
from orchestrator.execution import run_system
from orchestrator.fmu import FmuArchive
from orchestrator.ssp import write_ssd


def repacked(source, dest, extra: dict[str, bytes]):
    """``source`` copied entry by entry into ``dest``, then ``extra`` appended: a name already there is packed
    a second time (the Reference FMUs' CMake does this with a manifest)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, zin.read(info))
        with pytest.warns(UserWarning, match="Duplicate name"):  # zipfile says so, and writes it anyway
            for name, data in extra.items():
                zout.writestr(name, data)
    return dest


def test_an_entry_packed_twice_with_the_same_bytes_loads_with_a_warning_in_run_json(tmp_path, probe_fmu):
    with zipfile.ZipFile(probe_fmu) as zf:
        md = zf.read("modelDescription.xml")
    fmu = repacked(probe_fmu, tmp_path / "Probe.fmu", {"modelDescription.xml": md})
    archive = FmuArchive(fmu, cache=False)
    try:
        assert archive.md.modelName and len(archive.warnings) == 1
        assert "'modelDescription.xml' appears twice with the same bytes" in archive.warnings[0]
    finally:
        archive.close()
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(fmu)}, [], stop_time=0.2, step_size=0.1)
    out = tmp_path / "run"
    run = run_system(tmp_path / "s.ssd", out_dir=out)
    assert run.error is None and list(run.results["p.count"]) == [0, 1, 2]
    warnings = json.loads((out / "run.json").read_text())["warnings"]
    assert any("Probe.fmu: archive entry 'modelDescription.xml' appears twice with the same bytes" in w
               for w in warnings)  # fmt: skip


def test_an_entry_packed_twice_with_different_bytes_is_refused_naming_it(tmp_path, probe_fmu):
    with zipfile.ZipFile(probe_fmu) as zf:
        md = zf.read("modelDescription.xml")
    fmu = repacked(probe_fmu, tmp_path / "Probe.fmu", {"modelDescription.xml": md.replace(b"Probe", b"Probf", 1)})
    with pytest.raises(FmuLoadError) as info:
        FmuArchive(fmu, cache=False)
    assert "'modelDescription.xml' appears twice with different contents" in info.value.message
    assert info.value.file == str(fmu)


def test_an_ssp_archive_with_an_entry_packed_twice_runs_and_says_so(tmp_path, probe_fmu, capsys):
    write_ssd(tmp_path / "SystemStructure.ssd", "s", {"p": "resources/Probe.fmu"}, [], stop_time=0.1, step_size=0.1)
    ssd = (tmp_path / "SystemStructure.ssd").read_bytes()
    ssp = tmp_path / "s.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.write(probe_fmu, "resources/Probe.fmu")
        with pytest.warns(UserWarning):
            zf.writestr("SystemStructure.ssd", ssd)
    assert cli_main(["run", str(ssp), "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    assert "'SystemStructure.ssd' appears twice with the same bytes" in capsys.readouterr().err
    with zipfile.ZipFile(ssp, "a") as zf, pytest.warns(UserWarning):
        zf.writestr("SystemStructure.ssd", ssd + b"\n")
    assert cli_main(["run", str(ssp), "--out", str(tmp_path / "run2"), "--no-progress"]) != 0
    assert "appears twice with different contents" in capsys.readouterr().err
