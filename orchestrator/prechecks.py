"""What a run's command line can be checked against before its output folder is made: that the FMUs are
there, and the ``--set`` values, the parameter sets given with ``-p`` and the ``--record`` patterns against
their model descriptions (read from the archives; no FMU is instantiated, no native code runs). A mistake
of the command line then leaves no folder behind. A mistake of the system file itself is left to the run,
which records it in run.json (such a record of a run that failed before its first step never blocks the
next run into the folder: :func:`orchestrator.outputs.only_a_failed_start`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .errors import CosimError
from .execution import Execution
from .fmu import FmuArchive
from .wiring import resolve


def check_arguments_against_fmus(execution: Execution, parameter_sets: Sequence[str | Path] = ()) -> None:
    """Raise the CosimError the run would raise at load for a missing FMU, a ``--set`` or ``-p`` value of a
    variable that is not there or of the wrong type, or a ``--record`` pattern that matches nothing (the
    same checks, the same messages). The archives are opened (and extracted into the cache, where the run
    finds them again), then closed; any other error is the run's to report."""
    # the sources the command line gave: each value's (the --set values name theirs) and the parameter sets
    given = {v.file for v in execution.overrides.values()} | {str(p) for p in parameter_sets}
    given |= {str(Path(p).resolve()) for p in parameter_sets}
    by_path: dict[Path, FmuArchive] = {}
    archives: dict[str, FmuArchive] = {}
    try:
        for name, component in execution.system.components.items():
            if not component.source.is_file():
                FmuArchive(component.source, component=name)  # raises "FMU file not found", as the run would
            key = component.source.resolve()
            if key not in by_path:
                try:
                    by_path[key] = FmuArchive(component.source, component=name, lenient=execution.settings.lenient)
                except CosimError:
                    return  # an FMU the run refuses: it says why in run.json
            archives[name] = by_path[key]
        try:
            resolve(execution.system, archives, execution.overrides, strict=execution.settings.strict)
        except CosimError as exc:
            if exc.file in given:
                raise
            return
        saved, execution.archives = execution.archives, archives
        try:
            execution._record_columns()
        finally:
            execution.archives = saved
    finally:
        for archive in by_path.values():
            archive.close()
