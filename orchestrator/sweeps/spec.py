"""Study files: what a sweep varies, over which systems, and which metrics it collects (``docs/SWEEPS.md``).

A study file is TOML. :func:`load_study` reads and checks it completely before anything runs (every path,
every ``component.variable`` name against the FMU it names, every distribution and metric), so a mistake
is reported at once with the file, the key and the value, not 300 samples into a cluster run.

Samples are a pure function of the study and their index: sample ``i`` is draw ``d``, case ``c`` and grid
point ``g`` with ``i = (d * n_cases + c) * n_points + g``, and its random values come from a SplitMix64
stream seeded by a hash of (seed, d, parameter name). So a sample's inputs do not depend on the number of
workers, the order of completion, the number of samples (raising ``samples`` only appends) or the order
of the ``[random]`` entries, and every case and grid point sees the same realisation ``d`` (common random
numbers: controllers are compared on identical disturbances).
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import types
from ..errors import CosimError, did_you_mean
from ..execution import Execution, RunSettings
from ..fmu import array_elements, sha256_file
from ..limits import MAX_SAMPLES
from ..recording import select_columns, unmatched_text
from ..ssp import ParameterValue, SystemDescription, parameter_overrides, preset_parameter_set, read_ssd, value_type
from .analysis import COLUMN_STATISTICS, Analysis, resolve_analysis

DISTRIBUTIONS = {
    # kind -> (required keys, optional keys)
    "uniform": ({"low", "high"}, {"relative"}),
    "loguniform": ({"low", "high"}, {"relative"}),
    "normal": ({"mean", "std"}, {"relative"}),
    "choice": ({"values"}, set()),
}
TABLES = {"study", "fixed", "cases", "grid", "random", "plot"}
STUDY_KEYS = {"name", "description", "system", "preset", "parameter_sets", "values", "samples", "seed", "analysis",
              "stop_time", "step", "algorithm", "metrics"}  # fmt: skip
CASE_KEYS = {"name", "system", "preset", "parameter_sets", "values"}
FIXED_KEYS = {"parameter_sets", "values"}
PLOT_KEYS = {"metrics", "title"}
# The columns that describe a sample in a results file; inputs and metrics follow.
ROW_COLUMNS = ("sample", "case", "draw", "point", "key", "status", "error", "wall_time_s", "worker")


class StudyError(CosimError):
    """A study file that is malformed or names something that does not exist."""


def _plain_name(name: str) -> bool:
    return (
        bool(name) and name not in (".", "..") and not name.startswith(".")
        and not any(c in name for c in "/\\:") and all(c.isprintable() for c in name)
    )  # fmt: skip


def _scalar_type(value: Any) -> str | None:
    """The column type of a parameter value: bool, int, float or str (None if it is none of them)."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    return None


def _column_type(values: Sequence[Any]) -> str | None:
    kinds = {_scalar_type(v) for v in values}
    if kinds == {"int", "float"}:
        return "float"
    return kinds.pop() if len(kinds) == 1 else None


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def _digest(value: Any) -> str:
    return hashlib.sha256(_canonical(value).encode()).hexdigest()


@dataclass(frozen=True)
class Distribution:
    """A random parameter: ``uniform(low, high)``, ``loguniform(low, high)``, ``normal(mean, std)``,
    ``choice(values)``; with ``relative = true`` the drawn number multiplies the parameter's nominal value."""

    name: str
    kind: str
    low: float = 0.0
    high: float = 1.0
    mean: float = 0.0
    std: float = 1.0
    values: tuple = ()
    relative: bool = False

    def value(self, u0: float, u1: float, nominal: float | None = None) -> Any:
        """The parameter value for uniforms ``u0``, ``u1`` in [0, 1)."""
        if self.kind == "choice":
            return self.values[min(int(u0 * len(self.values)), len(self.values) - 1)]
        if self.kind == "uniform":
            x = self.low + (self.high - self.low) * u0
        elif self.kind == "loguniform":
            x = math.exp(math.log(self.low) + (math.log(self.high) - math.log(self.low)) * u0)
        else:  # Box-Muller: 1 - u0 is in (0, 1], so the logarithm is finite
            x = self.mean + self.std * math.sqrt(-2.0 * math.log(1.0 - u0)) * math.cos(2.0 * math.pi * u1)
        return x * nominal if self.relative else x

    def column_type(self) -> str:
        return _column_type(self.values) if self.kind == "choice" else "float"

    def describe(self) -> dict[str, Any]:
        keys = {"choice": ("values",), "normal": ("mean", "std")}.get(self.kind, ("low", "high"))
        out = {"distribution": self.kind, **{k: getattr(self, k) for k in keys}}
        if self.kind != "choice":
            out["relative"] = self.relative
        if self.kind == "choice":
            out["values"] = list(self.values)
        return out


def uniforms(seed: int, draw: int, name: str) -> tuple[float, float]:
    """The two uniform numbers in [0, 1) of parameter ``name`` in draw ``draw``: the top 53 bits of the
    first two 8-byte words of sha256("seed:draw:name"), each the exact float k / 2**53."""
    digest = hashlib.sha256(f"{seed}:{draw}:{name}".encode()).digest()
    u0, u1 = (int.from_bytes(digest[k : k + 8], "little") >> 11 for k in (0, 8))
    return u0 * 2.0**-53, u1 * 2.0**-53


@dataclass
class Case:
    """One system with its parameter sets and values: a controller of the comparison, say."""

    name: str
    system_path: Path
    system: SystemDescription
    preset: str | None
    parameter_sets: list[Path]
    overrides: dict[str, ParameterValue]
    fmus: dict[str, str]  # resolved FMU path -> sha256
    nominal: dict[str, Any]  # parameter -> its value in this case before any variation
    stop_time: float
    step: float
    algorithm: str
    fingerprint: str


def sample_key(case: Case, inputs: Mapping[str, Any]) -> str:
    """The key of a run of ``case`` with the varied values ``inputs``: 16 hex digits of the sha256 of the case's
    fingerprint (system, FMUs, every parameter in force, times, algorithm, metrics) and the inputs."""
    return _digest({"case": case.fingerprint, "inputs": dict(inputs)})[:16]


@dataclass(frozen=True)
class Sample:
    index: int
    case: str
    draw: int
    point: int
    inputs: dict[str, Any]
    key: str


@dataclass(frozen=True)
class SampleTask:
    """Everything a worker needs to run one sample; picklable, no open resources."""

    index: int
    key: str
    system: SystemDescription
    fmus: dict[str, str]
    overrides: dict[str, ParameterValue]
    stop_time: float
    step: float
    algorithm: str
    metrics: tuple[str, ...]
    analysis: Analysis


@dataclass
class Study:
    path: Path
    name: str
    description: str
    seed: int
    samples: int
    metrics: list[str]
    cases: list[Case]
    grid: dict[str, list[Any]]
    random: dict[str, Distribution]
    plot_metrics: list[str]
    plot_title: str
    input_types: dict[str, str] = field(default_factory=dict)
    analysis: Analysis = COLUMN_STATISTICS

    # ---------------------------------------------------------------------------------- samples
    @property
    def n_points(self) -> int:
        return math.prod(len(v) for v in self.grid.values())

    @property
    def n_samples(self) -> int:
        return self.samples * len(self.cases) * self.n_points

    @property
    def inputs(self) -> list[str]:
        """The varied parameters, in file order: grid, then random."""
        return [*self.grid, *self.random]

    def grid_point(self, point: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in reversed(list(self.grid)):  # the last entry varies fastest, like itertools.product
            point, k = divmod(point, len(self.grid[name]))
            out[name] = self.grid[name][k]
        return {name: out[name] for name in self.grid}

    def sample(self, index: int) -> Sample:
        if not 0 <= index < self.n_samples:
            raise IndexError(f"sample {index} is not in 0..{self.n_samples - 1}")
        draw, rest = divmod(index, len(self.cases) * self.n_points)
        case_index, point = divmod(rest, self.n_points)
        case = self.cases[case_index]
        inputs = self.grid_point(point)
        for name, dist in self.random.items():
            inputs[name] = dist.value(*uniforms(self.seed, draw, name), nominal=case.nominal.get(name))
        return Sample(index, case.name, draw, point, inputs, sample_key(case, inputs))

    def all_samples(self) -> list[Sample]:
        return list(self.iter_samples())

    def iter_samples(self, skip=()):
        """The samples in index order, made one at a time (a study of a million samples is not a list in
        memory), leaving out the indices in ``skip``."""
        for i in range(self.n_samples):
            if i not in skip:
                yield self.sample(i)

    def task(self, sample: Sample) -> SampleTask:
        case = next(c for c in self.cases if c.name == sample.case)
        overrides = dict(case.overrides)
        source = f"{self.path} (sample {sample.index})"  # name the study in errors about a varied value
        for name, value in sample.inputs.items():
            overrides[name] = ParameterValue(name, value_type(value)[0], value, source, None)
        return SampleTask(sample.index, sample.key, case.system, case.fmus, overrides, case.stop_time, case.step,
                          case.algorithm, tuple(self.metrics), self.analysis)  # fmt: skip

    # ---------------------------------------------------------------------------------- results
    def columns(self) -> dict[str, str]:
        """Column name -> type (int, float, bool, str) of a results row."""
        cols = {"sample": "int", "case": "str", "draw": "int", "point": "int", "key": "str", "status": "str",
                "error": "str", "wall_time_s": "float", "worker": "str"}  # fmt: skip
        cols.update({name: self.input_types[name] for name in self.inputs})
        cols.update({m: "float" for m in self.metrics})
        return cols

    def describe(self) -> dict[str, Any]:
        """What the results file's metadata keeps of the study (for plots and a reader)."""
        return {
            "study": str(self.path),
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "samples": self.samples,
            "n_samples": self.n_samples,
            "cases": [
                {
                    "name": c.name,
                    "system": str(c.system_path),
                    "preset": c.preset,
                    "parameter_sets": [str(p) for p in c.parameter_sets],
                    "stop_time": c.stop_time,
                    "step": c.step,
                    "algorithm": c.algorithm,
                    "fingerprint": c.fingerprint,
                }
                for c in self.cases
            ],  # fmt: skip
            "grid": self.grid,
            "random": {name: d.describe() for name, d in self.random.items()},
            "analysis": self.analysis.name,
            "metrics": self.metrics,
            "plot": {"metrics": self.plot_metrics, "title": self.plot_title},
        }


# ------------------------------------------------------------------------------------------ reading
class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


class _Reader:
    """Checks one study file; every error names the file, the key and the value."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.base = path.resolve().parent
        self._md_cache: dict[Path, Any] = {}

    def fail(self, key: str, value: Any, what: str) -> StudyError:
        shown = f" = {_canonical(value)}" if value is not _MISSING else ""
        return StudyError(f"{key}{shown}: {what}", file=self.path)

    def table(self, data: Any, key: str, allowed: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(key, data, "must be a table")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise self.fail(
                f"{key}.{unknown[0]}",
                data[unknown[0]],
                f"unknown key{did_you_mean(unknown[0], sorted(allowed))} (allowed: {', '.join(sorted(allowed))})",
            )
        return data

    def number(self, data: Mapping, key: str, where: str, *, positive: bool = False, default: Any = _MISSING) -> float:
        value = data.get(key, default)
        if value is _MISSING:
            raise self.fail(f"{where}.{key}", _MISSING, "is required")
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.fail(f"{where}.{key}", value, "must be a finite number")
        if positive and value <= 0:
            raise self.fail(f"{where}.{key}", value, "must be > 0")
        return float(value)

    def integer(self, data: Mapping, key: str, where: str, default: Any = _MISSING, minimum: int | None = None) -> int:
        value = data.get(key, default)
        if value is _MISSING:
            raise self.fail(f"{where}.{key}", _MISSING, "is required")
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"{where}.{key}", value, "must be an integer")
        if minimum is not None and value < minimum:
            raise self.fail(f"{where}.{key}", value, f"must be >= {minimum}")
        return value

    def string(self, data: Mapping, key: str, where: str, default: Any = _MISSING) -> str | None:
        value = data.get(key, default)
        if value is _MISSING:
            raise self.fail(f"{where}.{key}", _MISSING, "is required")
        if value is not None and not isinstance(value, str):
            raise self.fail(f"{where}.{key}", value, "must be a string")
        return value

    def file(self, text: Any, key: str, suffix: str) -> Path:
        if not isinstance(text, str) or not text:
            raise self.fail(key, text, "must be a file path (relative to the study file)")
        path = (self.base / text).resolve() if not Path(text).is_absolute() else Path(text)
        if not path.is_file():
            raise self.fail(key, text, f"file not found: {path}")
        if path.suffix != suffix:
            raise self.fail(key, text, f"expected a {suffix} file")
        return path

    def parameter_sets(self, data: Mapping, where: str) -> list[Path]:
        value = data.get("parameter_sets", [])
        if not isinstance(value, list):
            raise self.fail(f"{where}.parameter_sets", value, "must be a list of .ssv files")
        return [self.file(p, f"{where}.parameter_sets", ".ssv") for p in value]

    def values(self, data: Mapping, where: str) -> dict[str, Any]:
        value = data.get("values", {})
        if not isinstance(value, dict):
            raise self.fail(f"{where}.values", value, 'must be a table of "component.variable" = value')
        for name, v in value.items():
            if _scalar_type(v) is None or (isinstance(v, float) and not math.isfinite(v)):
                raise self.fail(f'{where}.values."{name}"', v, "must be a finite number, a boolean or a string")
        return dict(value)

    def model_description(self, fmu: Path, key: str):
        if fmu not in self._md_cache:
            from fmpy import read_model_description

            if not fmu.is_file():
                raise self.fail(key, str(fmu), "FMU file not found (run `auv-cosim build`)")
            try:
                self._md_cache[fmu] = read_model_description(str(fmu), validate=False)
            except Exception as exc:
                raise self.fail(key, str(fmu), f"cannot read the FMU's modelDescription.xml: {exc}") from None
        return self._md_cache[fmu]

    def check_parameter(self, system: SystemDescription, name: str, key: str, value: Any = _MISSING,
                        values: Sequence[Any] | None = None, shown: Any = _MISSING):  # fmt: skip
        """The FMU variable ``name`` (component.variable) names in ``system``, checked to be a parameter that
        takes ``value``'s type (or each of ``values``, a list the errors show whole; or none, showing ``shown``)."""
        checked = list(values) if values is not None else [] if value is _MISSING else [value]
        if values is not None:
            value = list(values)
        if shown is not _MISSING:
            value = shown
        component, dot, variable = name.partition(".")
        if not dot or not variable:
            raise self.fail(key, value, f"{name!r} must be named component.variable")
        if component not in system.components:
            raise self.fail(key, value, f"{system.path.name} has no component {component!r}"
                                        f"{did_you_mean(component, system.components)} "
                                        f"(have: {', '.join(system.components)})")  # fmt: skip
        fmu = system.components[component].source
        md = self.model_description(fmu, key)
        var = next((v for v in _scalars(md) if v.name == variable), None)
        if var is None:
            settable = [v.name for v in _scalars(md) if v.causality == "parameter" and v.variability != "constant"]
            raise self.fail(key, value, f"{fmu.name} (component {component!r}) has no variable {variable!r}"
                                        + did_you_mean(variable, settable))  # fmt: skip
        if var.causality != "parameter" or var.variability == "constant":
            raise self.fail(key, value, f"{component}.{variable} is not a settable parameter "
                                        f"(causality {var.causality}, variability {var.variability})")  # fmt: skip
        known = types.of_fmi3(var.type) if md.fmiVersion.startswith("3") else types.TYPES.get(var.type)
        if known is None or known.value == "bytes":
            raise self.fail(key, value, f"{component}.{variable} is of type {var.type}, which a study does not vary")
        accepts = {"float": {"int", "float"}, "int": {"int"}, "bool": {"bool"}, "str": {"str"}}[known.value]
        for v in checked:
            if _scalar_type(v) not in accepts:
                raise self.fail(key, value, f"{component}.{variable} is a {known.name} parameter ({v!r} is not)")
        return var


def _scalars(md) -> list:
    """Every variable of a model description, an FMI 3.0 array as its elements (``v[2]``, ``m[1,3]``), as the
    engine names them (:class:`~orchestrator.fmu.FmuArchive`)."""
    out: list = []
    for var in md.modelVariables:
        shape = getattr(var, "shape", ()) or ()
        out.extend(array_elements(var, shape) if shape else [var])
    return out


def _start_value(var) -> Any:
    if var.start is None:
        return None
    known = types.of_fmi3(var.type) or types.TYPES.get(var.type)  # FMI 2.0 names are FMI 3.0 names too
    if known is None or known.value in ("str", "bytes"):
        return var.start
    if known.value == "bool":
        return str(var.start).lower() in ("true", "1")
    return known.parse(var.start)


def _preset_file(reader: _Reader, system_path: Path, preset: str, where: str) -> Path:
    """``<system folder>/parameters/<system stem>_<preset>.ssv`` (systems/dlismc.ssd + tuned -> dlismc_tuned)."""
    path = preset_parameter_set(system_path, preset)
    folder = path.parent
    if not path.is_file():
        have = sorted(p.stem[len(system_path.stem) + 1 :] for p in folder.glob(f"{system_path.stem}_*.ssv"))
        raise reader.fail(f"{where}.preset", preset, f"no parameter set {path} (presets of {system_path.name}: "
                                                     f"{', '.join(have) or 'none'})")  # fmt: skip
    return path


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """A study (or tuning) file's TOML, with one-line errors naming the file."""
    if not path.is_file():
        raise StudyError(f"{what} not found", file=path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"not valid TOML: {exc}", file=path) from None
    except UnicodeDecodeError as exc:
        raise StudyError(f"not UTF-8 text (byte {exc.start}: {exc.reason})", file=path) from None
    except OSError as exc:
        raise StudyError(f"cannot be read: {exc.strerror or exc}", file=path) from None


def load_study(path: str | Path, samples: int | None = None, analysis: Analysis | None = None,
               max_samples: int | None = MAX_SAMPLES, preset: str | None = None) -> Study:  # fmt: skip
    """Read and check a study file; ``samples`` overrides its ``study.samples``; ``analysis`` is the one used
    when the file names none (default: :data:`~orchestrator.sweeps.analysis.COLUMN_STATISTICS`); a study of
    more than ``max_samples`` samples is refused (None: no limit); ``preset`` replaces every case's preset
    (the same realisations with other gains)."""
    path = Path(path)
    data = read_toml(path, "study file")
    study = parse_study(data, path, samples, analysis, preset)
    if max_samples is not None and study.n_samples > max_samples:
        raise StudyError(
            f"{study.n_samples} samples ({len(study.cases)} case(s) x {study.n_points} grid point(s) x {study.samples} "
            f"draw(s)) are more than the limit of {max_samples}: split the study, or raise the limit (--max-samples)",
            file=path,
        )  # fmt: skip
    return study


def parse_study(
    data: Mapping[str, Any],
    path: Path,
    samples: int | None = None,
    default_analysis: Analysis | None = None,
    preset: str | None = None,
) -> Study:
    r = _Reader(path)
    unknown = sorted(set(data) - TABLES)
    if unknown:
        hint = did_you_mean(unknown[0], sorted(TABLES))
        raise r.fail(unknown[0], data[unknown[0]], f"unknown table{hint} (allowed: {', '.join(sorted(TABLES))})")
    if "study" not in data:
        raise r.fail("study", _MISSING, "the [study] table is required")
    study = r.table(data["study"], "study", STUDY_KEYS)
    name = r.string(study, "name", "study", default=path.stem)
    if not _plain_name(name):
        raise r.fail("study.name", name, "must be a plain file name (it names the results file): no folder, no "
                                          "path separator, no '..', no control character")  # fmt: skip
    if preset is not None:  # the same study with other gains: its own name, so its own results file
        if not _plain_name(preset):
            raise StudyError(f"preset {preset!r} must be a plain name", file=path)
        name = f"{name}_{preset}"
    description = r.string(study, "description", "study", default="") or ""
    if preset is not None:
        description += f" [every case with preset {preset!r}]"
    n_draws = r.integer(study, "samples", "study", default=1, minimum=1)
    if samples is not None:
        if samples < 1:
            raise StudyError(f"--samples {samples} must be >= 1", file=path)
        n_draws = samples
    stop_time = r.number(study, "stop_time", "study", positive=True, default=None)
    step = r.number(study, "step", "study", positive=True, default=None)
    algorithm = r.string(study, "algorithm", "study", default=None)

    # The analysis and its metrics (checked against what each case records, below)
    reference = r.string(study, "analysis", "study", default=None)
    if reference is not None:
        try:
            analysis = resolve_analysis(reference)
        except ValueError as exc:
            raise r.fail("study.analysis", reference, str(exc)) from None
    else:
        analysis = default_analysis or COLUMN_STATISTICS
    metrics = study.get("metrics", ["*"])
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise r.fail("study.metrics", metrics, 'must be a non-empty list of metric names (or ["*"] for all)')
    if len(set(metrics)) != len(metrics):
        raise r.fail("study.metrics", metrics, "lists a metric twice")
    requested = list(metrics)

    # Grid and random draws
    grid_table = data.get("grid", {})
    if not isinstance(grid_table, dict):
        raise r.fail("grid", grid_table, 'must be a table of "component.variable" = [values]')
    grid: dict[str, list[Any]] = {}
    for pname, values in grid_table.items():
        key = f'grid."{pname}"'
        if not isinstance(values, list) or not values:
            raise r.fail(key, values, "must be a non-empty list of values")
        for v in values:
            if _scalar_type(v) is None or (isinstance(v, float) and not math.isfinite(v)):
                raise r.fail(key, values, f"value {v!r} is not a finite number, a boolean or a string")
        if _column_type(values) is None:
            raise r.fail(key, values, "mixes values of different types")
        if len({_canonical(v) for v in values}) != len(values):
            raise r.fail(key, values, "lists a value twice")
        grid[pname] = list(values)

    random_table = data.get("random", {})
    if not isinstance(random_table, dict):
        raise r.fail("random", random_table, 'must be a table of "component.variable" = { distribution = ... }')
    random: dict[str, Distribution] = {}
    for pname, entry in random_table.items():
        key = f'random."{pname}"'
        if pname in grid:
            raise r.fail(key, entry, "is varied in [grid] too: vary a parameter in one way only")
        if not isinstance(entry, dict):
            raise r.fail(key, entry, 'must be a table such as { distribution = "uniform", low = 0, high = 1 }')
        kind = entry.get("distribution", _MISSING)
        if kind not in DISTRIBUTIONS:
            hint = did_you_mean(kind, DISTRIBUTIONS) if isinstance(kind, str) else ""
            raise r.fail(f"{key}.distribution", kind, f"must be one of {', '.join(DISTRIBUTIONS)}{hint}")
        required, optional = DISTRIBUTIONS[kind]
        extra = sorted(set(entry) - required - optional - {"distribution"})
        if extra:
            takes = ", ".join(sorted(required | optional))
            raise r.fail(f"{key}.{extra[0]}", entry[extra[0]], f"is not a parameter of a {kind} distribution "
                                                               f"(it takes {takes})")  # fmt: skip
        relative = entry.get("relative", False)
        if not isinstance(relative, bool):
            raise r.fail(f"{key}.relative", relative, "must be true or false")
        if kind == "choice":
            values = entry.get("values", _MISSING)
            if not isinstance(values, list) or not values or _column_type(values) is None:
                raise r.fail(f"{key}.values", values, "must be a non-empty list of values of one type")
            dist = Distribution(pname, kind, values=tuple(values))
        elif kind == "normal":
            mean = r.number(entry, "mean", key)
            std = r.number(entry, "std", key)
            if std < 0:
                raise r.fail(f"{key}.std", std, "must be >= 0")
            dist = Distribution(pname, kind, mean=mean, std=std, relative=relative)
        else:
            low, high = r.number(entry, "low", key), r.number(entry, "high", key)
            if not low < high:
                raise r.fail(key, entry, f"needs low < high (low = {low!r}, high = {high!r})")
            if kind == "loguniform" and low <= 0:
                raise r.fail(f"{key}.low", low, "must be > 0 for a loguniform distribution")
            dist = Distribution(pname, kind, low=low, high=high, relative=relative)
        random[pname] = dist
    if random:
        seed = r.integer(study, "seed", "study")
    else:
        seed = r.integer(study, "seed", "study", default=0)
        if n_draws > 1:
            raise r.fail("study.samples", n_draws, "is more than 1 but there is no [random] table: every draw "
                                                   "would be the same run")  # fmt: skip

    # Cases
    fixed = r.table(data.get("fixed", {}), "fixed", FIXED_KEYS)
    fixed_sets = r.parameter_sets(fixed, "fixed")
    fixed_values = r.values(fixed, "fixed")
    for pname in fixed_values:
        if pname in grid or pname in random:
            raise r.fail(f'fixed.values."{pname}"', fixed_values[pname], "is varied too: drop one of the two")
    case_tables = data.get("cases")
    if case_tables is None:
        if "system" not in study:
            raise r.fail("study.system", _MISSING, "name a system here or give [[cases]]")
        case_tables = [{k: study[k] for k in CASE_KEYS - {"name"} if k in study}]
        case_where = ["study"]
    else:
        for k in ("system", "preset", "parameter_sets", "values"):
            if k in study:
                raise r.fail(f"study.{k}", study[k], "goes into each [[cases]] entry when there are cases")
        if not isinstance(case_tables, list) or not case_tables:
            raise r.fail("cases", case_tables, "must be a non-empty array of tables ([[cases]])")
        case_where = [f"cases[{k}]" for k in range(len(case_tables))]

    cases: list[Case] = []
    input_types: dict[str, str] = {}
    for where, table in zip(case_where, case_tables, strict=True):
        table = r.table(table, where, CASE_KEYS if where != "study" else CASE_KEYS - {"name"})
        system_path = r.file(table.get("system", _MISSING), f"{where}.system", ".ssd")
        try:
            system = read_ssd(system_path)
        except CosimError as exc:
            raise r.fail(f"{where}.system", table["system"], f"the system file does not load: {exc}") from None
        case_preset = preset if preset is not None else r.string(table, "preset", where, default=None)
        sets = list(fixed_sets)
        if case_preset is not None:
            sets.append(_preset_file(r, system_path, case_preset, where))
        sets += r.parameter_sets(table, where)
        case_values = {**fixed_values, **r.values(table, where)}
        for pname in case_values:
            if pname in grid or pname in random:
                raise r.fail(f'{where}.values."{pname}"', case_values[pname], "is varied too: drop one of the two")
        default_name = system_path.stem if case_preset is None else f"{system_path.stem}_{case_preset}"
        case_name = r.string(table, "name", where, default=default_name)
        if any(c.name == case_name for c in cases):
            raise r.fail(f"{where}.name", case_name, "is the name of another case: give each case a name")
        try:
            overrides = parameter_overrides(sets, case_values)
        except CosimError as exc:
            raise r.fail(f"{where}.parameter_sets", [str(s) for s in sets], str(exc)) from None
        for pname, value in case_values.items():
            r.check_parameter(system, pname, f'{where}.values."{pname}"', value)
        for pname, value in overrides.items():
            if pname.split(".", 1)[0] not in system.components:
                raise r.fail(f"{where}.parameter_sets", value.file, f"sets {pname!r}, a component "
                                                                    f"{system.path.name} does not have")  # fmt: skip

        # Nominal values: FMU start < the system's bindings < parameter sets < values.
        nominal: dict[str, Any] = {}
        for pname, values in grid.items():
            r.check_parameter(system, pname, f'grid."{pname}"', values=values)
        for pname, dist in random.items():
            if dist.kind == "choice":
                var = r.check_parameter(system, pname, f'random."{pname}".values', values=dist.values)
            else:
                var = r.check_parameter(system, pname, f'random."{pname}"', shown=dist.describe())
            if dist.kind != "choice" and var.type != "Real":
                raise r.fail(f'random."{pname}"', dist.describe(), f"{pname} is a {var.type} parameter: only Real "
                                                                   "parameters take a continuous distribution "
                                                                   "(use choice)")  # fmt: skip
            component, _, variable = pname.partition(".")
            value = _start_value(var)
            bound = system.component_parameters(component).get(variable)
            if bound is not None:
                value = bound.value
            if pname in overrides:
                value = overrides[pname].value
            if dist.relative:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise r.fail(f'random."{pname}".relative', True, f"{pname} has no numeric nominal value")
                nominal[pname] = float(value)
        for pname in grid:
            input_types[pname] = _column_type(grid[pname])
        for pname, dist in random.items():
            input_types[pname] = dist.column_type()

        # Settings, checked as the execution checks them
        try:
            check = Execution(system, RunSettings(stop_time=stop_time, step_size=step, algorithm=algorithm))
        except CosimError as exc:
            raise r.fail("study", {"stop_time": stop_time, "step": step, "algorithm": algorithm},
                         f"not valid for {system_path.name}: {exc.message}") from None  # fmt: skip
        fmus = {
            str(c.source.resolve()): sha256_file(c.source) for c in system.components.values() if c.source.is_file()
        }
        # every FMU is there and readable (the first that is not, in the system's order, is the error)
        variables = {c.name: _scalars(r.model_description(c.source, f"{where}.system"))
                     for c in system.components.values()}  # fmt: skip
        chosen, unmatched = select_columns(variables, analysis.record)
        if unmatched:
            what = f"the analysis {analysis.name!r} records {unmatched_text(variables, unmatched)}, which match nothing"
            what += " here"
            raise r.fail(f"{where}.system", table["system"], what)
        known = analysis.metric_names([f"{c}.{v.name}" for c, v in chosen])
        if requested == ["*"]:
            metrics = known if not cases else [m for m in metrics if m in known]
        for m in metrics:
            if m not in known:
                groups = sorted({k.split(".")[0] for k in known})
                raise r.fail("study.metrics", m, f"unknown metric of the analysis {analysis.name!r} for "
                                                 f"{system_path.name}{did_you_mean(m, known)} (names are "
                                                 f"<group>.<metric> with group in {', '.join(groups)})")  # fmt: skip
        effective = {
            comp: {n: [v.type, v.value] for n, v in sorted(system.component_parameters(comp).items())}
            for comp in system.components
        }
        for pname, v in overrides.items():
            comp, _, var_name = pname.partition(".")
            effective[comp][var_name] = [v.type, v.value]
        fingerprint = _digest({
            "ssd_sha256": sha256_file(system_path),
            "fmus": {c.name: fmus.get(str(c.source.resolve())) for c in system.components.values()},
            "parameters": effective,
            "stop_time": check.stop_time,
            "step": check.step_size,
            "start_time": check.start_time,
            "algorithm": check.algorithm_name,
            "analysis": analysis.name,
            "metrics": requested,
        })  # fmt: skip
        cases.append(Case(case_name, system_path, system, case_preset, sets, overrides, fmus, nominal,
                          check.stop_time, check.step_size, check.algorithm_name, fingerprint))  # fmt: skip

    reserved = set(ROW_COLUMNS) | set(metrics)
    for pname in [*grid, *random]:
        if pname in reserved:
            raise r.fail(pname, _MISSING, "collides with a results column")

    plot = r.table(data.get("plot", {}), "plot", PLOT_KEYS)
    plot_metrics = plot.get("metrics", [m for m in ("position.iae", "phi.rmse") if m in metrics] or metrics[:2])
    if not isinstance(plot_metrics, list) or not all(isinstance(m, str) and m in metrics for m in plot_metrics):
        raise r.fail("plot.metrics", plot_metrics, "must be a list of metrics the study collects (study.metrics)")
    plot_title = r.string(plot, "title", "plot", default=name) or name
    return Study(path, name, description, seed, n_draws, list(metrics), cases, grid, random, list(plot_metrics),
                 plot_title, input_types, analysis)  # fmt: skip
