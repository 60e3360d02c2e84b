"""Shared fixtures: the FMUs are built once per session by the project's own build command."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
sys.path.insert(0, str(TESTS))


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """The FMU extraction cache (orchestrator.fmu_cache) of the whole session, in a temporary folder: the
    tests never write into the user's own cache; the commands they start inherit it."""
    root = tmp_path_factory.mktemp("fmu_cache") / "cache"  # not made here: the engine makes it private
    previous = os.environ.get("AUV_COSIM_FMU_CACHE")
    os.environ["AUV_COSIM_FMU_CACHE"] = str(root)
    yield root
    if previous is None:
        os.environ.pop("AUV_COSIM_FMU_CACHE", None)
    else:
        os.environ["AUV_COSIM_FMU_CACHE"] = previous


@pytest.fixture(scope="session")
def fmu_paths() -> dict[str, Path]:
    """Model identifier -> path of every FMU, built (or found current) in build/fmus."""
    from fmus.build import build_all

    paths = build_all(ROOT / "build" / "fmus", log=None)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="session")
def c_fmus(fmu_paths) -> dict[str, Path]:
    """Model identifier -> path of every C twin (fmus/build_c.py), built (or found current) in build/fmus beside
    the Python ones."""
    from fmus.build_c import build_c_fmus

    return {p.stem: p for p in build_c_fmus(ROOT / "build" / "fmus", log=None)}


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    """The project's plain C host (fmus/c_fmu/host.c, tests/c_host.py), compiled once per session."""
    from c_host import compile_host

    return compile_host(tmp_path_factory.mktemp("host"))


@pytest.fixture(scope="session")
def hostile(tmp_path_factory) -> Path:
    """The hostile C FMU (tests/hostile.py: fault modes chosen by its parameters), built once per session."""
    from hostile import build_hostile_c_fmu

    return build_hostile_c_fmu(tmp_path_factory.mktemp("hostile"))


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory) -> Path:
    """The default probe FMU Probe.fmu (tests/probe.py, tests/test_fmus/probe.c), built once per session; the
    variants a test needs it builds itself."""
    from probe import build_probe_fmu

    return build_probe_fmu(tmp_path_factory.mktemp("probe"))


@pytest.fixture
def fmu(fmu_paths):
    """Factory for standalone FMU instances, freed at the end of the test."""
    from fmu_harness import StandaloneFmu

    made = []

    def make(name: str, instance_name: str = "fmu") -> StandaloneFmu:
        instance = StandaloneFmu(fmu_paths[name], instance_name)
        made.append(instance)
        return instance

    yield make
    for instance in made:
        instance.free()


@pytest.fixture(scope="session")
def blocks(tmp_path_factory) -> dict[str, Path]:
    """The master's test blocks (integrator and gain, tests/test_fmus), built once per session."""
    from fmus.build import FmuSource, build_fmu

    dest = tmp_path_factory.mktemp("test_fmus")
    out = {}
    for script, name in (
        ("mastertest_integrator_fmu.py", "MasterTestIntegrator"),
        ("mastertest_gain_fmu.py", "MasterTestGain"),
    ):
        out[name], _ = build_fmu(FmuSource(TESTS / "test_fmus" / script, name), dest)
    from hostile import build_c_integrator_fmu

    out["CIntegrator"] = build_c_integrator_fmu(dest)
    return out
