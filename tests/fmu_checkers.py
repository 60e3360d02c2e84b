"""Other tools' checks of an FMU, shared by the tests of the Python FMUs and of their C twins."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def fmutool() -> str:
    """fmu-manipulation-toolbox's command, from this environment (or PATH); the test fails without it."""
    tool = Path(sys.executable).with_name("fmutool")
    return str(tool) if tool.exists() else shutil.which("fmutool") or pytest.fail("fmutool is not installed")


def fmutool_check(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([fmutool(), "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)


def assert_fmutool_clean(path: Path) -> None:
    """fmutool's -check passes ``path`` as FMI 2.0 with no semantic error, and says ERROR or WARNING nowhere."""
    proc = fmutool_check(path)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, (path.name, out)
    assert "seems to be compliant with FMI-2.0" in out and "No semantic error" in out, (path.name, out)
    assert not re.search(r"ERROR|WARNING", out), (path.name, out)
