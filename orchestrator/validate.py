"""``auv-cosim validate``: check FMUs (archive, schema, ModelStructure, instantiate and step once) and system
files (every connection resolves, types and causalities match, no algebraic loop)."""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path

from fmpy.validation import validate_fmu

from .errors import CosimError
from .fmu import FmuArchive, FmuInstance


def check_fmu(path: Path, step: float | None = None) -> list[str]:
    """Problems of one FMU, empty when it is fine."""
    try:
        archive = FmuArchive(path)
    except CosimError as exc:
        return [exc.message]
    try:
        problems = list(validate_fmu(str(path)))
    except Exception as exc:  # fmpy's validator on an archive ours accepted; its own failure is a finding too
        problems = [f"fmpy's validation failed: {type(exc).__name__}: {exc}"]
    try:
        inputs = {v.name for v in archive.md.modelVariables if v.causality == "input"}
        undeclared = [u.variable.name for u in archive.md.outputs if u.dependencies is None and inputs]
        if undeclared:
            problems.append(
                f"outputs {', '.join(undeclared[:4])}{'...' if len(undeclared) > 4 else ''} declare no dependencies "
                "(a master must assume they depend on every input)"
            )
        h = step or (archive.md.defaultExperiment.stepSize if archive.md.defaultExperiment else None) or 1e-3
        instance = FmuInstance(archive, "validate")
        try:
            instance.setup_experiment(0.0)
            instance.enter_initialization_mode()
            instance.exit_initialization_mode()
            instance.time = 0.0
            instance.do_step(0.0, float(h))
            outputs = [v.name for v in archive.md.modelVariables if v.causality == "output"]
            if outputs:
                instance.get_values(outputs)
            instance.terminate()
        except CosimError as exc:
            problems.append(f"does not instantiate and step once: {exc.message}")
        finally:
            instance.free()
    except CosimError as exc:
        problems.append(exc.message)
    finally:
        archive.close()
    return problems


def check_system(path: Path) -> list[str]:
    from .execution import Execution

    try:
        execution = Execution(path)
    except CosimError as exc:
        return [str(exc)]
    try:
        execution.load()
        execution.wiring.dependency_order(str(path))
    except CosimError as exc:
        return [str(exc)]
    finally:
        execution.close()
    return []


def validate_paths(paths: Sequence[Path], log=print) -> int:
    """Check each file; return how many have problems."""
    bad = 0
    for path in paths:  # each file is checked and reported, whatever the files before it held
        try:
            if path.suffix == ".fmu":
                problems = check_fmu(path)
            elif path.suffix == ".ssd":
                problems = check_system(path)
            else:
                problems = ["not an .fmu or .ssd file"]
        except CosimError as exc:
            problems = [str(exc)]
        except (OSError, zipfile.BadZipFile) as exc:  # an unreadable file (fmpy's own checks open it again)
            problems = [f"cannot be read: {exc}"]
        if problems:
            bad += 1
        if log:
            log(f"{'ok' if not problems else 'PROBLEMS'}: {path}")
            for p in problems:
                log(f"    {p}")
    return bad
