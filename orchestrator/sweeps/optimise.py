"""Tuning: the parameters of a study's cases searched by optimisation over runs on Dask (docs/TUNING.md).

A tuning file is a study file (:mod:`.spec`: ``[study]``, ``[fixed]``, ``[[cases]]``) whose cases search
parameters instead of sampling them, with two more tables::

    [optimiser]
    population = 24          # members of every generation, the same for every case
    generations = 30         # after the initial one: population * (generations + 1) runs per case
    strategy = "best1bin"    # scipy.optimize.differential_evolution's strategy, mutation, recombination
    mutation = [0.5, 1.0]
    recombination = 0.7
    failed_cost = 1e6        # the cost of a run that fails (diverges, or an FMU rejects a value)

    [cost]                   # cost = sum over the entries of weight * (sum of the metrics the entry names)
    "position.iae" = 1.0
    "{phi,theta,psi}.iae" = 10.0   # {a,b} alternatives and fnmatch wildcards (* ? [...]) name several

    [[cases]]                # as in a study: name, system, preset, parameter_sets, values; and
    [cases.search]           # one search variable per entry; {a,b} sets several parameters to one value
    "controller.alpha1_{x,y,z}" = { low = 0.01, high = 100.0, scale = "log" }

The optimiser is scipy's differential evolution (``updating="deferred"``: a generation is evaluated as one
batch of tasks), in the search space of each variable (its logarithm for ``scale = "log"``), with no
early stop (``atol < 0``) and no local polish, so every case gets exactly its budget of runs. Its
initial population is a Latin hypercube and its own draws come from ``study.seed``, the same for every
case: a tuning is reproducible, and its result a function of the file alone.

Every evaluation is a row of the case's results file (a sweep results file: :func:`~.store.read_rows`
reads it; ``sample`` = evaluation index, ``draw`` = generation, ``point`` = member), with the values of the
search variables, every metric of the analysis and the cost. On ``resume`` the optimiser starts again from
its seed; an evaluation whose row is on file with the key of the same run (:func:`~.spec.sample_key`:
the case's fingerprint and the parameter values) is read back instead of run, its cost recomputed from the
recorded metrics bit for bit, so the optimiser retraces its path and runs only what was not done. Costs
are computed from the recorded metrics, so changing the weights keeps every run on file.
"""

from __future__ import annotations

import datetime as _dt
import fnmatch
import math
import re
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CosimError
from .analysis import Analysis
from .runner import SweepProgress, connect, outcome_of, prepare_cluster, sample_row, study_files, submit_sample
from .spec import (
    ROW_COLUMNS,
    TABLES,
    Sample,
    Study,
    StudyError,
    _plain_name,
    _Reader,
    parse_study,
    read_toml,
    sample_key,
)
from .store import DONE, ResultsFile, read_meta

OPTIMISER_KEYS = {"method", "population", "generations", "strategy", "mutation", "recombination", "failed_cost"}
METHODS = ("differential_evolution",)
SCALES = ("linear", "log")
STRATEGIES = ("best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp", "randtobest1bin",
              "randtobest1exp", "currenttobest1bin", "currenttobest1exp", "best2exp", "best2bin")  # fmt: skip
RETRIES = 2
"""Times an evaluation whose task ended as ``error`` or ``lost`` (not the run's fault) is submitted again
before the tuning stops (the finished rows stay on file; resume goes on from there)."""
MIN_POPULATION = 5
"""scipy's differential evolution needs at least five members."""


def expand(pattern: str) -> list[str]:
    """``a_{x,y}.b`` -> ``["a_x.b", "a_y.b"]`` (every ``{...}`` group, left to right); no group: itself."""
    match = re.search(r"\{([^{}]*)\}", pattern)
    if match is None:
        return [pattern]
    head, tail = pattern[: match.start()], pattern[match.end() :]
    return [name for alt in match.group(1).split(",") for name in expand(head + alt.strip() + tail)]


@dataclass(frozen=True)
class Dimension:
    """One search variable: the parameters it sets (one value for all), its bounds and scale."""

    name: str
    parameters: tuple[str, ...]
    low: float
    high: float
    scale: str = "linear"

    @property
    def bounds(self) -> tuple[float, float]:
        """The bounds in the optimiser's space (log10 of the value for a log scale)."""
        if self.scale == "log":
            return math.log10(self.low), math.log10(self.high)
        return self.low, self.high

    def value(self, u: float) -> float:
        """The parameter value of the optimiser's coordinate ``u``."""
        return float(10.0**u) if self.scale == "log" else float(u)

    def describe(self) -> dict[str, Any]:
        return {"parameters": list(self.parameters), "low": self.low, "high": self.high, "scale": self.scale}


@dataclass(frozen=True)
class Cost:
    """cost = sum over the entries of weight * (sum of the metrics the entry names); a metric that is missing
    or not finite makes the run count as failed (``failed_cost``)."""

    weights: dict[str, float]
    metrics: dict[str, tuple[str, ...]]  # entry -> the metrics it names
    failed_cost: float

    def terms(self, row: Mapping[str, Any]) -> dict[str, float] | None:
        """The weighted term of each entry, or None when the row has no usable value for one of them."""
        out = {}
        for entry, weight in self.weights.items():
            total = 0.0
            for m in self.metrics[entry]:
                v = row.get(m)
                if v is None or not math.isfinite(v):
                    return None
                total += v
            out[entry] = weight * total
        return out

    def __call__(self, row: Mapping[str, Any]) -> float:
        """The cost of a results row: ``failed_cost`` unless it completed with every metric finite."""
        if row.get("status") != "completed":
            return self.failed_cost
        terms = self.terms(row)
        return self.failed_cost if terms is None else math.fsum(terms.values())

    def describe(self) -> dict[str, Any]:
        return {"weights": dict(self.weights), "metrics": {k: list(v) for k, v in self.metrics.items()},
                "failed_cost": self.failed_cost}  # fmt: skip


@dataclass
class TuningCase:
    name: str
    study: Study  # a study of this case alone (its system, parameter sets, settings, analysis, every metric)
    dimensions: list[Dimension]

    @property
    def case(self):
        return self.study.cases[0]


@dataclass
class Tuning:
    path: Path
    name: str
    description: str
    seed: int
    population: int
    generations: int
    strategy: str
    mutation: tuple[float, float] | float
    recombination: float
    cost: Cost
    cases: list[TuningCase]
    analysis: Analysis

    @property
    def evaluations_per_case(self) -> int:
        return self.population * (self.generations + 1)

    def describe(self) -> dict[str, Any]:
        return {
            "tuning": str(self.path), "name": self.name, "description": self.description, "seed": self.seed,
            "method": METHODS[0], "population": self.population, "generations": self.generations,
            "evaluations_per_case": self.evaluations_per_case, "strategy": self.strategy,
            "mutation": list(self.mutation) if isinstance(self.mutation, tuple) else self.mutation,
            "recombination": self.recombination, "cost": self.cost.describe(),
            "cases": {c.name: {d.name: d.describe() for d in c.dimensions} for c in self.cases},
        }  # fmt: skip


# ------------------------------------------------------------------------------------------ reading
def load_tuning(path: str | Path, analysis: Analysis | None = None, population: int | None = None,
                generations: int | None = None, stop_time: float | None = None) -> Tuning:  # fmt: skip
    """Read and check a tuning file completely (every case, parameter, bound and cost entry); ``population``,
    ``generations`` and ``stop_time`` override the file's (a quick run)."""
    path = Path(path)
    data = read_toml(path, "tuning file")
    r = _Reader(path)
    allowed = (TABLES - {"grid", "random", "plot"}) | {"optimiser", "cost"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise r.fail(unknown[0], data[unknown[0]], f"unknown table (allowed: {', '.join(sorted(allowed))})")
    study = dict(r.table(data.get("study", {}), "study", {"name", "description", "analysis", "seed", "stop_time",
                                                          "step", "algorithm"}))  # fmt: skip
    name = r.string(study, "name", "study", default=path.stem)
    if not _plain_name(name):
        raise r.fail("study.name", name, "must be a plain file name (it names the results folder)")
    seed = r.integer(study, "seed", "study")
    if stop_time is not None:
        study["stop_time"] = stop_time

    opt = r.table(data.get("optimiser", {}), "optimiser", OPTIMISER_KEYS)
    method = r.string(opt, "method", "optimiser", default=METHODS[0])
    if method not in METHODS:
        raise r.fail("optimiser.method", method, f"must be one of {', '.join(METHODS)}")
    pop = population if population is not None else r.integer(opt, "population", "optimiser", minimum=MIN_POPULATION)
    if pop < MIN_POPULATION:
        raise StudyError(f"a population of {pop} is too small (differential evolution needs {MIN_POPULATION})",
                         file=path)  # fmt: skip
    gens = generations if generations is not None else r.integer(opt, "generations", "optimiser", minimum=0)
    strategy = r.string(opt, "strategy", "optimiser", default="best1bin")
    if strategy not in STRATEGIES:
        raise r.fail("optimiser.strategy", strategy, f"must be one of {', '.join(STRATEGIES)}")
    mutation = opt.get("mutation", [0.5, 1.0])
    if isinstance(mutation, list):
        if len(mutation) != 2 or not all(isinstance(m, int | float) for m in mutation) or not (
                0 <= mutation[0] <= mutation[1] <= 2):  # fmt: skip
            raise r.fail("optimiser.mutation", mutation, "must be a number or [low, high] within [0, 2]")
        mutation = (float(mutation[0]), float(mutation[1]))
    else:
        mutation = r.number(opt, "mutation", "optimiser")
        if not 0 <= mutation <= 2:
            raise r.fail("optimiser.mutation", mutation, "must be within [0, 2]")
    recombination = r.number(opt, "recombination", "optimiser", default=0.7)
    if not 0 <= recombination <= 1:
        raise r.fail("optimiser.recombination", recombination, "must be within [0, 1]")
    failed_cost = r.number(opt, "failed_cost", "optimiser", default=1e6)

    weights_table = data.get("cost", {})
    if not isinstance(weights_table, dict) or not weights_table:
        raise r.fail("cost", weights_table, 'must be a table of "metric" = weight, with at least one entry')
    weights = {entry: r.number(weights_table, entry, "cost") for entry in weights_table}

    case_tables = data.get("cases")
    if not isinstance(case_tables, list) or not case_tables:
        raise r.fail("cases", case_tables, "must be a non-empty array of tables ([[cases]]), each with a search")
    cases: list[TuningCase] = []
    cost: Cost | None = None
    for k, table in enumerate(case_tables):
        where = f"cases[{k}]"
        if not isinstance(table, dict):
            raise r.fail(where, table, "must be a table")
        table = dict(table)
        search = table.pop("search", None)
        case_name = r.string(table, "name", where)
        if not _plain_name(case_name) or any(c.name == case_name for c in cases):
            raise r.fail(f"{where}.name", case_name, "must be a plain file name (it names the results file), "
                                                     "different for every case")  # fmt: skip
        one = {"study": {**study, "name": f"{name}-{case_name}", "metrics": ["*"]}, "cases": [table]}
        if "fixed" in data:
            one["fixed"] = data["fixed"]
        parsed = parse_study(one, path, default_analysis=analysis)
        given = {
            **(data.get("fixed", {}).get("values", {}) if isinstance(data.get("fixed"), dict) else {}),
            **(table.get("values", {}) if isinstance(table.get("values"), dict) else {}),
        }
        dims = _dimensions(r, parsed, search, where, given)
        cases.append(TuningCase(case_name, parsed, dims))
        matched = {}
        for entry in weights:
            names = [m for pattern in expand(entry) for m in parsed.metrics if fnmatch.fnmatchcase(m, pattern)]
            if not names:
                raise r.fail(
                    f'cost."{entry}"',
                    weights[entry],
                    f"names no metric of the analysis {parsed.analysis.name!r} for case {case_name}",
                )
            matched[entry] = tuple(dict.fromkeys(names))
        if cost is not None and matched != cost.metrics:
            raise r.fail('cost', weights, f"names other metrics for case {case_name} than for the first case: "
                                           "every case must have the same cost")  # fmt: skip
        cost = Cost(weights, matched, failed_cost)
    return Tuning(path, name, r.string(study, "description", "study", default="") or "", seed, pop, gens, strategy,
                  mutation, recombination, cost, cases, cases[0].study.analysis)  # fmt: skip


def _dimensions(r: _Reader, study: Study, search: Any, where: str, given: Mapping[str, Any]) -> list[Dimension]:
    """The search variables of a case; ``given``: the values the file sets for it (``[fixed]`` and the case's)."""
    if not isinstance(search, dict) or not search:
        raise r.fail(f"{where}.search", search, 'must be a table of "component.variable" = { low = ..., high = ... }')
    case = study.cases[0]
    seen: set[str] = set()
    dims = []
    for key, spec in search.items():
        k = f'{where}.search."{key}"'
        if not isinstance(spec, dict):
            raise r.fail(k, spec, 'must be a table such as { low = 0.1, high = 10.0, scale = "log" }')
        extra = sorted(set(spec) - {"low", "high", "scale"})
        if extra:
            raise r.fail(f"{k}.{extra[0]}", spec[extra[0]], "unknown key (allowed: high, low, scale)")
        low, high = r.number(spec, "low", k), r.number(spec, "high", k)
        scale = r.string(spec, "scale", k, default="linear")
        if scale not in SCALES:
            raise r.fail(f"{k}.scale", scale, f"must be one of {', '.join(SCALES)}")
        if not low < high:
            raise r.fail(k, spec, f"needs low < high (low = {low!r}, high = {high!r})")
        if scale == "log" and low <= 0:
            raise r.fail(f"{k}.low", low, "must be > 0 on a log scale")
        names = expand(key)
        for pname in names:
            var = r.check_parameter(case.system, pname, k, shown=spec)
            if var.type != "Real":
                raise r.fail(k, spec, f"{pname} is a {var.type} parameter: only Real parameters can be searched")
            if pname in seen:
                raise r.fail(k, spec, f"{pname} is searched twice")
            if pname in given:
                raise r.fail(k, spec, f"{pname} is also given a value (values of the case or of [fixed]): drop one")
            seen.add(pname)
        dims.append(Dimension(key, tuple(names), low, high, scale))
    return dims


# ------------------------------------------------------------------------------------------ running
@dataclass
class CaseResult:
    """What the tuning of one case found."""

    case: str
    best: dict[str, float]  # search variable -> value
    parameters: dict[str, float]  # component.variable -> value (every parameter the variables set)
    cost: float
    terms: dict[str, float] | None
    best_evaluation: int
    evaluations: int
    ran: int  # run in this session (the others were read back from the results file)
    wall_time_s: float  # this session
    tuning_time_s: float  # every session of the results file: the time the tuning of this case took
    out: str
    message: str
    history: list[float] = field(default_factory=list)  # the cost of every evaluation, in order


@dataclass
class TuningSummary:
    out: Path
    cases: list[CaseResult] = field(default_factory=list)
    wall_time_s: float = 0.0
    startup_s: float = 0.0
    workers: int = 0
    scheduler: str = ""

    @property
    def tuning_time_s(self) -> float:
        """The time the tuning took over every session that ran part of it (a resumed one included)."""
        return sum(c.tuning_time_s for c in self.cases)

    def describe(self, tuning: Tuning) -> dict[str, Any]:
        return {**tuning.describe(), "wall_time_s": self.wall_time_s, "tuning_time_s": self.tuning_time_s,
                "startup_s": self.startup_s,
                "workers": self.workers, "scheduler": self.scheduler,
                "cases_result": [asdict(c) for c in self.cases]}  # fmt: skip


def results_file(out: Path, case: TuningCase) -> Path:
    return out / f"{case.name}.csv"


def _columns(case: TuningCase) -> dict[str, str]:
    cols = case.study.columns()
    base = {k: v for k, v in cols.items() if k in ROW_COLUMNS}
    metrics = {k: v for k, v in cols.items() if k not in ROW_COLUMNS}
    return {**base, **{d.name: "float" for d in case.dimensions}, **metrics, "cost": "float"}


class _Evaluator:
    """The optimiser's objective for one case: a generation at a time, each member read back from the
    results file or run on the cluster."""

    def __init__(self, tuning: Tuning, case: TuningCase, client, store: ResultsFile, done: Mapping[int, dict],
                 bar: SweepProgress) -> None:  # fmt: skip
        self.tuning, self.case, self.client, self.store, self.done = tuning, case, client, store, dict(done)
        self.bar = bar
        self.session = uuid.uuid4().hex[:8]
        self.index = 0
        self.generation = 0
        self.ran = 0
        self.failed = 0  # evaluations whose run did not complete (their cost is failed_cost)
        self.costs: list[float] = []
        self.rows: list[dict[str, Any]] = []

    def sample(self, u: np.ndarray, member: int) -> tuple[Sample, dict[str, float]]:
        values = {d.name: d.value(x) for d, x in zip(self.case.dimensions, u, strict=True)}
        inputs = {p: values[d.name] for d in self.case.dimensions for p in d.parameters}
        sample = Sample(self.index, self.case.name, self.generation, member, inputs,
                        sample_key(self.case.case, inputs))  # fmt: skip
        self.index += 1
        return sample, values

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Costs of the members ``x`` (shape (n dimensions, S), scipy's vectorized call)."""
        x = np.atleast_2d(x)
        members = [self.sample(x[:, j], j) for j in range(x.shape[1])]
        rows: dict[int, dict[str, Any]] = {}
        todo = []
        for sample, values in members:
            row = self.done.get(sample.index)
            if row is not None and row["key"] == sample.key:
                rows[sample.index] = row
                self.failed += row["status"] != "completed"
                self.bar.update(self.failed)
            else:
                todo.append((sample, values))
        rows.update(self._run(todo))
        costs = []
        for sample, _ in members:
            row = rows[sample.index]
            self.rows.append(row)
            costs.append(self.tuning.cost(row))
        self.costs += costs
        self.generation += 1
        return np.asarray(costs, dtype=float)

    def _run(self, todo: Sequence[tuple[Sample, dict[str, float]]]) -> dict[int, dict[str, Any]]:
        """Run the members ``todo`` on the cluster; their rows by evaluation index, written as they finish."""
        from distributed import as_completed

        study = self.case.study
        pending: dict[str, tuple[Any, Sample, dict[str, float], int]] = {}
        queue = as_completed()

        def submit(sample: Sample, values: dict[str, float], attempt: int) -> None:
            session = self.session if attempt == 0 else f"{self.session}-r{attempt}"
            future = submit_sample(self.client, study, sample, session)
            pending[future.key] = (future, sample, values, attempt)
            queue.add(future)

        for sample, values in todo:
            submit(sample, values, 0)
        out: dict[int, dict[str, Any]] = {}
        try:
            for future in queue if pending else ():
                _, sample, values, attempt = pending.pop(future.key)
                outcome = outcome_of(future)
                future.release()
                if outcome.get("status") not in DONE:
                    if attempt >= RETRIES:
                        raise CosimError(f"evaluation {sample.index} of {self.case.name} ended as "
                                         f"{outcome.get('status')} {attempt + 1} times: {outcome.get('error')}; the "
                                         "evaluations that finished are on file: resume to go on",
                                         file=self.tuning.path)  # fmt: skip
                    submit(sample, values, attempt + 1)
                    continue
                row = {**sample_row(sample, outcome), **values}
                row["cost"] = self.tuning.cost(row)
                self.store.write(row)
                self.ran += 1
                self.failed += row["status"] != "completed"
                self.bar.update(self.failed)
                out[sample.index] = row
        finally:
            if pending:  # interrupted or stopped: leave nothing queued on a shared cluster
                self.client.cancel([f for f, *_ in pending.values()])
        return out


def tune_case(tuning: Tuning, case: TuningCase, client, out: Path, resume: bool, force: bool,
              bar: SweepProgress) -> CaseResult:  # fmt: skip
    """Tune one case on ``client``'s cluster; its evaluations in ``out/<case>.csv``."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    path = results_file(out, case)
    meta = {**case.study.describe(), "tuning": tuning.describe()}
    store, done = ResultsFile.open(path, _columns(case), meta, keys=None, resume=resume, force=force)
    evaluate = _Evaluator(tuning, case, client, store, done, bar)
    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    try:
        bounds = [d.bounds for d in case.dimensions]
        low, high = np.array(bounds, dtype=float).T
        unit = qmc.LatinHypercube(d=len(bounds), rng=np.random.default_rng([tuning.seed, 0])).random(tuning.population)
        result = differential_evolution(
            # atol < 0: the convergence test (std of the costs <= atol + tol |mean|) never passes, so every case
            # runs its whole budget, even one whose population ends with equal costs
            evaluate, bounds, strategy=tuning.strategy, maxiter=tuning.generations, tol=0.0, atol=-1.0,
            mutation=tuning.mutation, recombination=tuning.recombination, rng=np.random.default_rng([tuning.seed, 1]),
            polish=False, init=qmc.scale(unit, low, high), updating="deferred", vectorized=True,
        )  # fmt: skip
    finally:
        store.close({"ran": evaluate.ran, "read_back": evaluate.index - evaluate.ran, "started": started,
                     "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                     "wall_time_s": time.perf_counter() - t0})  # fmt: skip
    best_index = int(np.argmin(evaluate.costs))
    best_row = evaluate.rows[best_index]
    best = {d.name: best_row[d.name] for d in case.dimensions}
    if float(result.fun) != evaluate.costs[best_index]:  # the optimiser keeps the best member it met: the same run
        raise CosimError(f"the optimiser reports a best cost {result.fun!r} that no evaluation of {case.name} has "
                         f"(best on file: {evaluate.costs[best_index]!r})", file=tuning.path)  # fmt: skip
    parameters = {p: best[d.name] for d in case.dimensions for p in d.parameters}
    sessions = read_meta(path)["sessions"]
    return CaseResult(case.name, best, parameters, evaluate.costs[best_index], tuning.cost.terms(best_row), best_index,
                      evaluate.index, evaluate.ran, time.perf_counter() - t0, sum(x["wall_time_s"] for x in sessions),
                      str(path), str(result.message), list(evaluate.costs))  # fmt: skip


def run_tuning(tuning: Tuning, out: str | Path, *, client=None, scheduler: str | None = None,
               workers: int | None = None, resume: bool = False, force: bool = False, progress: bool = True,
               quiet: bool = True, quiet_progress: bool = False,
               log: Callable[[str], None] | None = print) -> TuningSummary:  # fmt: skip
    """Tune every case of ``tuning`` one after the other, with the same budget, cost and seed, on the cluster
    of ``client`` (or ``scheduler``, or a new local cluster of ``workers`` processes); evaluations under
    ``out``. An existing results file needs ``resume`` (go on from it) or ``force`` (start afresh)."""
    out = Path(out)
    summary = TuningSummary(out)
    t_connect = time.perf_counter()
    with connect(scheduler, workers, client, quiet) as c:
        files = {p: sha for tc in tuning.cases for p, sha in study_files(tc.study).items()}
        prepare_cluster(c, files)
        summary.scheduler = c.scheduler.address
        summary.workers = len(c.nthreads())
        t0 = time.perf_counter()
        summary.startup_s = t0 - t_connect
        total = tuning.evaluations_per_case * len(tuning.cases)
        if log is not None:
            log(f"tuning {tuning.name!r}: {len(tuning.cases)} case(s) x {tuning.population} members x "
                f"{tuning.generations + 1} generations = {total} runs on {summary.workers} worker(s) at "
                f"{summary.scheduler}; evaluations in {out}")  # fmt: skip
        bar = SweepProgress(total, 0, tuning.name, enabled=progress, quiet=quiet_progress)
        try:
            for case in tuning.cases:
                result = tune_case(tuning, case, c, out, resume, force, bar)
                summary.cases.append(result)
                if log is not None:
                    log(f"{case.name}: best cost {result.cost:.6g} at evaluation {result.best_evaluation} of "
                        f"{result.evaluations} ({result.ran} run now, {result.evaluations - result.ran} read back) "
                        f"in {result.wall_time_s:.1f} s")  # fmt: skip
        finally:
            bar.close()
            summary.wall_time_s = time.perf_counter() - t0
    return summary
