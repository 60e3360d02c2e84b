"""The public API (issue 21, section 3): ``orchestrator`` exports its facade with ``__all__``, imports it only
when used, and every example of docs/API.md runs as written."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import orchestrator

ROOT = Path(__file__).resolve().parent.parent
API = ROOT / "docs" / "API.md"


def examples() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", API.read_text(), re.M | re.S)


def test_every_public_name_resolves_to_the_object_of_its_module():
    import importlib

    assert len(orchestrator.__all__) == len(set(orchestrator.__all__))
    for name, module in orchestrator._EXPORTS.items():
        assert getattr(orchestrator, name) is getattr(importlib.import_module(f"orchestrator.{module}"), name)
    assert set(orchestrator.__all__) <= set(dir(orchestrator))


def test_api_md_names_every_public_name():
    text = API.read_text()
    missing = [name for name in orchestrator._EXPORTS if f"`{name}`" not in text]
    assert missing == []


def test_importing_the_package_loads_none_of_the_engine():
    code = "import sys, orchestrator; print([m for m in sys.modules if m.startswith(('orchestrator.', 'fmpy'))])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_examples_of_api_md_run_in_order(fmu_paths, tmp_path, monkeypatch):
    for name in ("systems", "build"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    monkeypatch.chdir(tmp_path)  # the examples' relative paths, and their outputs in results/, land here
    blocks = examples()
    assert len(blocks) >= 8
    namespace: dict = {}
    printed = io.StringIO()
    for block in blocks:
        with contextlib.redirect_stdout(printed):
            exec(compile(block, str(API), "exec"), namespace)
    out = printed.getvalue().splitlines()
    assert out[0] == "('time', 'plant.x', 'plant.y', 'controller.tau_u')" and out[1] == "201 2.0"
    assert "completed 100 1.0 True" in out and "failed False" in out and "True" in out
    assert any("must be a positive number" in line for line in out)
    assert "gauss-seidel 0.01 500 {'controller': 5}" in out
    assert any(line.startswith("finished: completed peak |x| = ") for line in out)
    assert "RunResult ['plant.x']" in out
    assert "['gauss-seidel', 'jacobi'] gauss-seidel" in out
    assert "0.1 0.598737" in out  # ten explicit Euler steps of x' = -x/2 over fake slaves: 0.95 ** 10
    assert "ParameterError controller Kp_xx" in out
    assert out[-1] == "0.2"
