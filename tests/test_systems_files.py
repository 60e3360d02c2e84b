"""The committed system files: the paper's wiring, and presets generated from their one source."""

from pathlib import Path

import pytest

from auv_cosim.systems import paper_connections, write_parameter_sets
from orchestrator.ssp import read_ssd, read_ssv

SYSTEMS = Path(__file__).resolve().parent.parent / "systems"


@pytest.mark.parametrize("folder", ["parameters", "c/parameters"])
def test_parameter_sets_are_current_with_controllers_toml(tmp_path, folder):
    generated = write_parameter_sets(tmp_path)
    assert {p.name for p in generated} == {p.name for p in (SYSTEMS / folder).glob("*.ssv")}
    for path in generated:

        def values(p):
            return {k: (v.type, v.value) for k, v in read_ssv(p).items()}

        assert values(path) == values(SYSTEMS / folder / path.name), (
            f"{folder}/{path.name} is stale: run `auv-cosim systems --refresh --parameters-only`"
        )


def test_systems_parameters_only_writes_the_parameter_sets_of_both_kinds_of_system(tmp_path):
    """`tune --write-preset` regenerates the committed sets with `systems --refresh --parameters-only`:
    the C systems' sets must come out of it too, the same as the Python systems'."""
    from auv_cosim.cli import main

    assert main(["systems", "--parameters-only", "--dir", str(tmp_path), "-q"]) == 0
    python, c = (
        sorted(p.name for p in (tmp_path / "parameters").glob("*.ssv")),
        sorted(p.name for p in (tmp_path / "c" / "parameters").glob("*.ssv")),
    )
    assert python and python == c == sorted(p.name for p in (SYSTEMS / "c" / "parameters").glob("*.ssv"))


def test_each_system_wires_the_papers_block_diagram():
    for controller, fmu in (("dlismc", "DlismcController"), ("pid", "PidController"), ("dlpid", "DlpidController")):
        system = read_ssd(SYSTEMS / f"{controller}.ssd")
        assert set(system.components) == {"plant", "disturbance", "reference", "controller"}
        assert system.components["controller"].source.name == f"{fmu}.fmu"
        links = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections}
        assert links == set(paper_connections()) and len(links) == 6 + 6 + 12 + 18
        assert system.experiment.stop_time == 100.0 and system.experiment.step_size == 0.01
        assert system.parameters["reference.scene"].value == 1
