"""The studies on the C twins are generated from the Python ones (auv_cosim/c_studies.py): the committed
files are current, and they differ from their Python studies in nothing but the systems they run."""

from __future__ import annotations

import tomllib

import pytest

from auv_cosim.c_studies import C_STUDIES, STUDIES_DIR, StudyTwinError, c_study_text


@pytest.mark.parametrize("source", sorted(C_STUDIES))
def test_the_committed_c_study_is_current(source):
    committed = (STUDIES_DIR / C_STUDIES[source]).read_text(encoding="utf-8")
    assert committed == c_study_text(STUDIES_DIR / source), (
        f"studies/{C_STUDIES[source]} is stale: run `auv-cosim systems --refresh`")  # fmt: skip


@pytest.mark.parametrize("source", sorted(C_STUDIES))
def test_the_c_study_runs_the_c_systems_with_everything_else_the_python_studys(source):
    python = tomllib.loads((STUDIES_DIR / source).read_text(encoding="utf-8"))
    c = tomllib.loads((STUDIES_DIR / C_STUDIES[source]).read_text(encoding="utf-8"))
    assert c["study"]["name"] == python["study"]["name"] + "_c"
    assert [case["system"] for case in c["cases"]] == [
        case["system"].replace("../systems/", "../systems/c/") for case in python["cases"]]  # fmt: skip
    for key in ("samples", "seed", "stop_time", "step", "metrics", "analysis"):
        assert c["study"][key] == python["study"][key]
    assert c["random"] == python["random"] and c["fixed"]["values"] == python["fixed"]["values"]


def test_a_path_into_systems_written_otherwise_is_refused(tmp_path):
    study = tmp_path / "s.toml"
    text = (STUDIES_DIR / "robustness.toml").read_text(encoding="utf-8")
    study.write_text(text.replace('"../systems/pid.ssd"', '"../../systems/pid.ssd"'), encoding="utf-8")
    with pytest.raises(StudyTwinError, match="s.toml:"):
        c_study_text(study)
