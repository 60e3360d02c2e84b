"""The rendering step of the reproduction report: ``docs/REPRODUCTION.md`` from ``claims.json`` alone.

The prose lives in ``templates/REPRODUCTION.md``: blocks (a line ``@@ name`` starts one) of Markdown with
``$placeholders`` (:class:`string.Template`), so a change of wording is not a change of code. This module
only formats numbers, builds tables and decides which blocks a run's numbers call for; every number comes
from the claims it is given.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path
from string import Template
from typing import Any

from auv_core.names import AXES
from auv_cosim.metrics import ANGULAR_PER_METRE, Convergence
from auv_cosim.scenarios import PAPER_CONTROLLERS as CONTROLLERS
from auv_cosim.scenarios import PAPER_SCENES as SCENES
from auv_cosim.scenarios import PRESETS

from .claims import DEGENERATE, own_gains

TEMPLATE = Path(__file__).resolve().parent / "templates" / "REPRODUCTION.md"
MULTIRATE_SMALL = 5.0
"""[%] a change of the multirate figures from the fastest controller rate to the slowest that the report
calls small."""
ORDER = ("reproduced", "depends on the definition", "not reproduced", "within noise", "tie", "not comparable")


@cache
def blocks(path: Path = TEMPLATE) -> dict[str, Template]:
    """The template's blocks by name (the text before the first ``@@`` line is the file's own comment)."""
    out: dict[str, list[str]] = {}
    name = None
    for line in path.read_text().splitlines():
        if line.startswith("@@ "):
            name = line[3:].strip()
            if name in out:
                raise ValueError(f"{path}: block {name!r} defined twice")
            out[name] = []
        elif name is not None:
            out[name].append(line)
    return {k: Template("\n".join(v).strip("\n")) for k, v in out.items()}


def fill(block: str, **values: Any) -> str:
    """The block with its placeholders filled (every one must be given: a missing value is an error)."""
    return blocks()[block].substitute({k: str(v) for k, v in values.items()})


def phrase(block: str, **values: Any) -> str:
    """A block that goes inside a sentence of another: filled, on one line."""
    return " ".join(fill(block, **values).split())


# ------------------------------------------------------------------------------------------ formatting
def num(value: Any, spec: str = ".3g", missing: str = "n/c") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def g(value: float) -> str:
    """A number in %g, exponents without padding: 1e-6, not 1e-06."""
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), f"{value:g}")


def pct(value: float | None, bound: str = "exact") -> str:
    if value is None:
        return "n/a"
    prefix = {"lower": ">= ", "upper": "<= "}.get(bound, "")
    return f"{prefix}{value:.1f} %"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def tally(counts: Mapping[str, int]) -> str:
    return ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) or "none"


def verdict_counts(entries: Sequence[Mapping[str, Any]], **match: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for e in entries:
        if all(e.get(k) == v for k, v in match.items()):
            out[e["verdict"]] = out.get(e["verdict"], 0) + 1
    return out


def _label(kind: str) -> str:
    return CONTROLLERS.get(kind, kind)


def _ratio(claims: Mapping[str, Any]) -> str:
    return f"{claims['facts']['dlismc_paper_alpha_ratio']['x']:.0e}".replace("+", "")


def _definition(key: str) -> str:
    fields = dict(part.split("=") for part in key.split(","))
    return Convergence(float(fields["band"]), float(fields["dwell"]), fields["entry"]).label


def _run(claims: Mapping[str, Any], preset: str, scene: int, controller: str) -> Mapping[str, Any]:
    for r in claims["runs"]:
        if (r["preset"], r["scene"], r["controller"]) == (preset, scene, controller):
            return r
    raise KeyError((preset, scene, controller))


# ---------------------------------------------------------------------------------------------- report
def render(claims: Mapping[str, Any]) -> str:
    """The Markdown report from ``claims.json`` (its only input: every number below comes from there)."""
    parts = [
        _header(claims),
        _summary(claims),
        _steps(claims),
        _best(claims),
        _noise(claims),
        _verification(claims),
        _convergence(claims),
        _thrust(claims),
        _roll(claims),
        _robustness(claims),
        _sensitivity(claims),
        _ablation(claims),
        _multirate(claims),
        _per_run(claims),
        _not_reproduced(claims),
    ]
    return "\n\n".join(p for p in parts if p).rstrip() + "\n"


def _header(claims) -> str:
    gen, grid, noise = claims["generated"], claims["definitions"], claims["noise_design"]
    git, m = gen["git"], gen["machine"]
    dirty = git["modified_tracked_files"]
    return fill(
        "header", command=gen["command"], date=gen["date"], wall=f"{gen['wall_time_s']:.0f}", jobs=gen["jobs"],
        hostname=m["hostname"], platform=m["platform"], cpus=m["cpus"], python=m["python"], numpy=m["numpy"],
        scipy=m["scipy"], fmpy=m["fmpy"], commit=git["commit"],
        dirty=(f"with uncommitted changes to {', '.join(f'`{f}`' for f in dirty)}." if dirty
               else "with no uncommitted changes to tracked files."),
        citation=claims["paper"]["citation"],
        monte_carlo_file=_data_files(claims),
        stop_time=g(gen["stop_time"]), step_ms=g(gen["step_size"] * 1000),
        default_definition=_definition(grid["default"]), n_definitions=len(grid["definitions"]),
        bands=", ".join(g(b) for b in grid["bands"]),
        angular_bands=", ".join(g(b * ANGULAR_PER_METRE) for b in grid["bands"]),
        dwells=", ".join(g(d) for d in grid["dwells"]), tracking_limit=g(grid["tracking_limit"]),
        reruns=noise["reruns"], perturbation=g(noise["perturbation"]),
        n_counted=sum(1 for d in grid["definitions"] if d not in DEGENERATE),
    )  # fmt: skip


def _data_files(claims) -> str:
    """The Monte Carlo results and the tuning summary a report holds, as links."""
    mc, auto, tuning = claims["monte_carlo_study"], claims.get("monte_carlo_auto_study"), claims.get("tuning")
    parts = [f"[`reproduction/{mc['file']}`](reproduction/{mc['file']}) (the Monte Carlo study)" if mc
             else "no Monte Carlo results (not part of this run)"]  # fmt: skip
    if auto:
        parts.append(f"[`reproduction/{auto['file']}`](reproduction/{auto['file']}) (the same with the `auto` gains)")
    wide = claims.get("monte_carlo_wide_study")
    if wide:
        parts.append(f"[`reproduction/{wide['file']}`](reproduction/{wide['file']}) (the wide Monte Carlo study)")
    if tuning:
        parts.append(f"[`reproduction/{tuning['file']}`](reproduction/{tuning['file']}) (the tuning that made the "
                     "`auto` gains)")  # fmt: skip
    return ", ".join(parts)


# ---------------------------------------------------------------------------------------------- summary
def _summary_rows(claims) -> list[tuple[str, list[Mapping[str, Any]], str]]:
    """(claim, its entries, how an entry is named) of every family of the summary."""
    conv = claims["convergence"]
    rv = claims["roll_verdicts"]
    rows = []
    for preset in PRESETS:
        rows.append((f"DLISMC converges faster than DLPID and PID (x, y, z; both scenes), `{preset}` presets",
                     [e for e in conv if e["preset"] == preset], "convergence"))  # fmt: skip
    rows.append(("thrust within +-200 N and smooth (each run once)", [e for e in claims["thrust"] if own_gains(e)],
                 "thrust"))  # fmt: skip
    for claim in ("DLISMC stabilises roll", "DLPID cannot stabilise roll", "compensation improves DLISMC roll"):
        rows.append((f"{claim} under reaction torque (every preset, both modes)",
                     [e for e in rv if e["claim"] == claim], "roll"))  # fmt: skip
    rows.append(("DLISMC more robust to +-20 % plant model error than the baseline",
                 claims["robustness_comparisons"], "robustness"))  # fmt: skip
    rows.append(("each controller within 2x its nominal final error under +-20 % model error",
                 claims["robustness"], "model"))  # fmt: skip
    for key in ("monte_carlo", "monte_carlo_auto"):
        mc = claims.get(key)
        if mc and mc["present"]:
            presets = _monte_carlo_presets(claims, key)
            rows.append((f"DLISMC better than the baseline under random disturbances (Monte Carlo), {presets}",
                         mc["comparisons"], "monte_carlo"))  # fmt: skip
    wide = claims.get("monte_carlo_wide")
    if wide and wide["present"]:
        rows.append(("DLISMC better than the baseline, wide Monte Carlo (both scenes; initial state, disturbance "
                     "and plant drawn; `auto` gains; win rate's 95 % CI above 1/2)", wide["comparisons"],
                     "monte_carlo_wide"))  # fmt: skip
    return rows


def _monte_carlo_presets(claims, key: str) -> str:
    """``DLISMC `tuned`, PID `paper`, ...``: the gains of the cases of a Monte Carlo study."""
    study = claims[f"{key}_study"]["study"]
    return ", ".join(f"{c['name']} `{c['preset']}`" for c in study["cases"])


def entry_name(kind: str, e: Mapping[str, Any]) -> str:
    """A short name of one entry of a claim family, for the summary's lists."""
    if kind == "convergence":
        return f"scene {e['scene']} {e['axis']} vs {e['baseline']} (`{e['preset']}`)"
    if kind == "thrust":
        return f"{e['controller']} `{e['preset']}` scene {e['scene']}"
    if kind == "roll":
        return f"scene {e['scene']}, {e['mode']} torque, `{e['preset']}`"
    if kind == "robustness":
        return f"DLISMC vs {e['baseline']}, scene {e['scene']} (`{e['presets']}` presets)"
    if kind == "model":
        return (
            f"{_label(e['controller'])} `{e['preset']}` scene {e['scene']}, {e['side']} {e['group']} x{e['factor']:g}"
        )
    if kind == "monte_carlo_wide":
        return f"scene {e['scene']} DLISMC vs {e['baseline']}, {e['metric']}"
    return f"DLISMC vs {e['baseline']}, {e['metric']}"


def verdict_lists(rows) -> tuple[list[list[str]], list[str], list[str]]:
    """For (claim, entries, kind) rows: the verdict table's rows, and the claims that hold and that do not
    hold (or only under some definitions), one line each, naming the entries (a tally for ``model``, too many
    runs to list)."""
    body, holds, fails = [], [], []
    for claim, entries, kind in rows:
        c = verdict_counts(entries)
        body.append([claim, *(str(c.get(v, 0)) for v in ORDER)])
        good = [entry_name(kind, e) for e in entries if e["verdict"] == "reproduced"]
        bad = [entry_name(kind, e) for e in entries if e["verdict"] in ("not reproduced", "depends on the definition")]
        if kind == "model":
            good = [f"{c.get('reproduced', 0)} of {len(entries)} runs"] if good else []
            bad = [f"{len(bad)} of {len(entries)} runs"] if bad else []
        holds += [f"- {claim}: " + "; ".join(good)] if good else []
        fails += [f"- {claim}: " + "; ".join(bad)] if bad else []
    return body, holds, fails


def _summary(claims) -> str:
    header = ["claim (docs/MODEL.md section 9)", *ORDER]
    body, holds, fails = verdict_lists(_summary_rows(claims))
    return fill("summary", table=table(header, body), holds="\n".join(holds) or "- nothing",
                fails="\n".join(fails) or "- nothing", verification=_verification_summary(claims),
                step_ms=g(claims["generated"]["step_size"] * 1000), converged=_steps_summary(claims))  # fmt: skip


# ------------------------------------------------------------------------------------------ step size
def _ms(step: float) -> str:
    return f"{g(step * 1000)} ms"


def _steps_summary(claims) -> str:
    """The headline verdicts where they stop changing with the step (the step-size study), beside 10 ms."""
    st = claims.get("steps") or {}
    if not st.get("present"):
        return fill("steps_summary_missing")
    steps = st["steps"]
    rows = [[f["title"], *(f"{f['coarse'].get(v, 0)} / {f['fine'].get(v, 0)}" for v in ORDER)]
            for f in st["families"]]  # fmt: skip
    holds, fails, moving = [], [], []
    for f in st["families"]:
        members = [e for e in st["entries"] if e["family"] == f["family"]]
        good = [f"{e['name']} (from {_ms(e['settled_step'])})" for e in members
                if e["fine"] == "reproduced" and e["settled"]]  # fmt: skip
        bad = [f"{e['name']} ({e['fine']}, from {_ms(e['settled_step'])})" for e in members
               if e["fine"] in ("not reproduced", "depends on the definition") and e["settled"]]  # fmt: skip
        still = [f"{e['name']} ({' -> '.join(e['verdicts'][repr(s)] for s in steps[-2:])})" for e in members
                 if not e["settled"]]  # fmt: skip
        holds += [f"- {f['title']}: " + "; ".join(good)] if good else []
        fails += [f"- {f['title']}: " + "; ".join(bad)] if bad else []
        moving += [f"- {f['title']}: " + "; ".join(still)] if still else []
    return fill("steps_summary", coarse=_ms(steps[0]), fine=_ms(steps[-1]),
                table=table(["claim", *(f"{v}: {_ms(steps[0])} / converged" for v in ORDER)], rows),
                holds="\n".join(holds) or "- nothing", fails="\n".join(fails) or "- nothing",
                moving="\n".join(moving) or "- nothing: every verdict is the same at the two finest steps")  # fmt: skip


STEP_FIGURES = (
    ("phi.final_rms", "final-20 s roll RMS [rad]", ".3g", 1.0),
    ("tau_p.saturated_fraction", "tau_p at the limit [%]", ".1f", 100.0),
    ("tau_q.saturated_fraction", "tau_q at the limit [%]", ".1f", 100.0),
    ("tau_q.chattering", "TV(tau_q) [N m]", ".0f", 1.0),
)
"""The figures of the relay-like runs the step-size section shows at every step."""


def _step_entry(e: Mapping[str, Any]) -> str:
    """An entry of the step study named with its claim where the name alone is ambiguous (the roll claims)."""
    return e["name"] if e["family"] in ("convergence", "thrust") else f"{e['family']}: {e['name']}"


def _steps(claims) -> str:
    st = claims.get("steps") or {}
    if not st.get("present"):
        return fill("steps_missing")
    steps = st["steps"]
    cols = [_ms(s) for s in steps]
    rf = claims["relay_facts"]
    bound = rf["stability_bound"]
    relay_rows = []
    for c, ratio in rf["ratio"].items():
        gains = [rf["loop_gain"][c].get(repr(s)) for s in steps]
        relay_rows.append([c, g(ratio), *(num(x, ".3g") + (" **(> 2)**" if x is not None and x > bound else "")
                                          for x in gains)])  # fmt: skip
    family_rows = [[f["title"], *(tally(f["per_step"].get(repr(s), {})) for s in steps),
                    f"{f['moved']} of {f['entries']}", str(f["still_moving"])] for f in st["families"]]  # fmt: skip
    moves = [[_step_entry(e), *(e["verdicts"].get(repr(s), "-") for s in steps),
              _ms(e["settled_step"]) if e["settled"] else "**still moving**"]
             for e in st["entries"] if e["moves"]]  # fmt: skip
    final_rows, relay_runs = [], []
    for r in st["figures"]:
        values = r["values"]["position.final_rms"]
        first, last = values.get(repr(steps[0])), values.get(repr(steps[-1]))
        change = num(100 * (last - first) / first, "+.1f") + " %" if first and last is not None else "n/a"
        final_rows.append([_label(r["controller"]), r["preset"], str(r["scene"]),
                           *(num(values.get(repr(s)), ".4g") for s in steps), change])  # fmt: skip
        if r["preset"] == "paper" and r["controller"] in ("dlismc", "pid"):
            for name, label, spec, scale in STEP_FIGURES:
                v = r["values"][name]
                relay_runs.append(
                    [
                        f"{_label(r['controller'])} `paper` scene {r['scene']}",
                        label,
                        *(num(None if v.get(repr(s)) is None else scale * v[repr(s)], spec) for s in steps),
                    ]
                )
    ratio_x = rf["ratio"]["x"]
    phi = rf["ratio"]["phi"]
    return fill(
        "steps", steps=", ".join(cols), coarse=cols[0], fine=cols[-1], runs=len(st["figures"]),
        wall=f"{st['wall_time_s']:.0f}" if st.get("wall_time_s") is not None else "n/a",
        ratio_x=f"{ratio_x:.0e}".replace("+", ""), ratio_phi=g(phi), coarse_gain=g(steps[0] * phi),
        bound=g(bound), h_phi=g(1000 * bound / phi), nu_d=g(rf["nu_d_max_linear"]),
        nu_d_angular=g(rf["nu_d_max_angular"]),
        relay_table=table(["coordinate", "alpha2/alpha1 [1/s]", *(f"h alpha2/alpha1 at {c}" for c in cols)],
                          relay_rows),
        family_table=table(["claim", *cols, "entries whose verdict moves", f"still moving at {cols[-1]}"],
                           family_rows),
        moves_table=table(["claim entry", *cols, "settled from"], moves) if moves else "No verdict moves.",
        final_table=table(["controller", "gains", "scene", *(f"final-20 s RMS e_pos [m], {c}" for c in cols),
                           f"change {cols[0]} -> {cols[-1]}"], final_rows),
        relay_runs=table(["run", "figure", *cols], relay_runs),
    )  # fmt: skip


def _verification_summary(claims) -> str:
    v = claims["verification"]
    relay = {(r["scene"], r["controller"], r["preset"]) for r in v["relay"]}
    within = [c for c in v["cases"] if c["within_tolerance"]]
    outside = [c for c in v["cases"] if not c["within_tolerance"]]
    smooth_outside = [c for c in outside if (c["scene"], c["controller"], c["preset"]) not in relay]
    common = {"within": len(within), "cases": len(v["cases"]), "tolerance": g(v["tolerance"])}
    if smooth_outside:
        names = ", ".join(f"scene {c['scene']} {c['controller']} `{c['preset']}`" for c in smooth_outside)
        return fill("verification_summary_smooth", names=names, **common)
    if outside:
        return fill("verification_summary_relay", outside=len(outside), **common)
    return fill("verification_summary_all", **common)


# ---------------------------------------------------------------------------------------- at its best
BEST_FAMILIES = (
    ("DLISMC converges faster than DLPID and PID (x, y, z; both scenes)", "convergence", "convergence", "preset"),
    ("thrust within +-200 N and smooth", "thrust", "thrust", "preset"),
    ("DLISMC stabilises roll under reaction torque", "roll_verdicts", "roll", "preset"),
    ("DLPID cannot stabilise roll under reaction torque", "roll_verdicts", "roll", "preset"),
    ("compensation improves DLISMC roll under reaction torque", "roll_verdicts", "roll", "preset"),
    ("DLISMC more robust to +-20 % plant model error than the baseline", "robustness_comparisons", "robustness",
     "presets"),
    ("each controller within 2x its nominal final error under +-20 % model error", "robustness", "model", "preset"),
)  # fmt: skip
"""The claim families of the summary, and the field of an entry that names its preset."""


def best_verdict_rows(claims, preset: str = "auto") -> list[tuple[str, list[Mapping[str, Any]], str]]:
    """(claim, its entries with the ``preset`` gains, how an entry is named) per claim family."""
    rows = []
    for claim, section, kind, field in BEST_FAMILIES:
        entries = [e for e in claims[section] if e.get(field) == preset]
        if section == "roll_verdicts":
            entries = [e for e in entries if claim.startswith(e["claim"])]
        rows.append((claim, entries, kind))
    auto = claims.get("monte_carlo_auto")
    if auto and auto["present"]:
        rows.append(("DLISMC better than the baseline under random disturbances (Monte Carlo)", auto["comparisons"],
                     "monte_carlo"))  # fmt: skip
    return rows


AT_BOUND = 0.05
"""A best value within 5 % of the search range (of its logarithm, on a log scale) of a bound is "at" it."""


def _at_bound(value: float, d: Mapping[str, Any]) -> str:
    """`` (at the upper bound)`` when the tuning's best value of a search variable sits at a bound: a wider
    range might have done better, and the reader should know."""
    f = math.log10 if d["scale"] == "log" else (lambda x: x)
    lo, hi, x = f(d["low"]), f(d["high"]), f(value)
    if x - lo <= AT_BOUND * (hi - lo):
        return " (at the lower bound)"
    if hi - x <= AT_BOUND * (hi - lo):
        return " (at the upper bound)"
    return ""


def _best(claims) -> str:
    best, t = claims.get("best"), claims.get("tuning")
    if not best or not best["present"] or not t:
        return fill("best_missing", reason=claims["generated"].get("tuning_reason") or "no tuning summary")
    weights = "; ".join(f"{g(w)} x `{entry}`" for entry, w in t["cost"]["weights"].items())
    results = {r["case"]: r for r in t["cases_result"]}
    search_rows = []
    for case, dims in t["cases"].items():
        best_values = results[case]["best"]
        for name, d in dims.items():
            search_rows.append([case, f"`{name}`", g(d["low"]), g(d["high"]), d["scale"],
                                num(best_values[name], ".4g") + _at_bound(best_values[name], d)])  # fmt: skip
    by_gains = {(e["controller"], e["gains"]): e for e in best["gains"]}
    result_rows = []
    for case, r in results.items():
        e = by_gains.get((case, "auto"))
        # best_evaluation is the 0-based index of the tuning's history; the plot counts evaluations from 1
        result_rows.append(
            [
                case,
                str(r["evaluations"]),
                str(r["best_evaluation"] + 1),
                num(r["cost"], ".6g"),
                num(e["cost"].get("1") if e else None, ".6g"),
                num(e["tuning_difference"] if e else None, ".1e"),
                f"{r['tuning_time_s']:.0f}",
            ]
        )
    runs = {(x["kind"], x["gains"], x["scene"]): x["metrics"] for x in claims["runs"]}
    cost_rows = []
    for e in best["gains"]:
        cells = [e["controller"], e["gains"]]
        for scene in SCENES:
            cells.append(num(e["cost"].get(str(scene)), ".1f"))
        cells.append(num(e["ratio"], ".2f"))
        for scene in SCENES:
            m = runs.get((e["kind"], e["gains"], scene), {})
            cells.append(f"{num(m.get('position.iae'), '.1f')} / {num(m.get('position.final_rms'), '.3f')}")
        m1 = runs.get((e["kind"], e["gains"], 1), {})
        cells.append(num(m1.get("phi.rmse"), ".4f"))
        cells.append(num(100 * max(m1.get(f"tau_{a}.saturated_fraction") or 0.0 for a in AXES), ".1f"))
        cells.append(num(sum(m1.get(f"tau_{a}.chattering") or 0.0 for a in AXES), ".0f"))
        cost_rows.append(cells)
    ranking = "; ".join(f"Scene {scene}: " + " < ".join(names) for scene, names in best["ranking"].items())
    verdict_rows, holds, fails = verdict_lists(best_verdict_rows(claims))
    evaluations = t["evaluations_per_case"]
    return fill(
        "best", tuning_file=t["tuning_file"], seed=t["seed"], population=t["population"],
        generations=t["generations"] + 1, evaluations=evaluations, strategy=t["strategy"], weights=weights,
        failed_cost=g(t["cost"]["failed_cost"]), wall=f"{t['tuning_time_s'] / 60:.1f}", workers=t["workers"],
        search=table(["controller", "search variable (one value for all it names)", "low", "high", "scale", "best"],
                     search_rows),
        results=table(["controller", "evaluations", "best at evaluation (counted from 1, as in the plot)",
                       "best cost (tuning, C twins)",
                       "cost of the same gains, Scene 1 run of this report (Python FMUs)", "relative difference",
                       "tuning time [s]"], result_rows),
        figure=claims["extra_figures"].get("tuning") or "",
        costs=table(["controller", "gains", *(f"cost, Scene {s}" for s in SCENES), "Scene 2 / Scene 1",
                     *(f"position IAE [m s] / final-20 s RMS [m], Scene {s}" for s in SCENES), "roll RMS S1 [rad]",
                     "time at limit S1, worst channel [%]", "TV(tau) S1, all channels"], cost_rows),
        ranking=ranking, monte_carlo=_monte_carlo(claims, "monte_carlo_auto"),
        verdicts=table(["claim, `auto` gains", *ORDER], verdict_rows), holds="\n".join(holds) or "- nothing",
        fails="\n".join(fails) or "- nothing",
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------- noise
def _noise(claims) -> str:
    d = claims["noise_design"]
    rows = []
    for e in claims["noise_floor"]:
        cells = [_label(e["controller"]), e["preset"], str(e["scene"])]
        for name in ("position.iae", "position.final_rms", "phi.rmse", "phi.final_rms"):
            cells.append(f"{num(e[name]['nominal'], '.4g')} +- {num(e[name]['relative'], '.2g')} %")
        cells += [f"{e['convergence_fragile']} of {e['convergence_definitions']}",
                  num(e["convergence_max_spread"], ".3g", "none")]  # fmt: skip
        rows.append(cells)
    header = ["controller", "gains", "scene", "position IAE [m s], spread", "final-20 s RMS e_pos [m], spread",
              "roll RMS [rad], spread", "final-20 s roll RMS [rad], spread", "convergence times that come and go",
              "largest spread of a convergence time [s]"]  # fmt: skip
    n = claims["noise_floor"][0]["convergence_definitions"] if claims["noise_floor"] else 0
    return fill("noise", reruns=d["reruns"], perturbation=g(d["perturbation"]), definitions=n,
                table=table(header, rows))  # fmt: skip


# --------------------------------------------------------------------------------------- verification
def _verification(claims) -> str:
    v = claims["verification"]
    rows = [[str(c["scene"]), c["controller"], c["preset"], num(c["max_position"], ".2e"),
             num(c["max_attitude"], ".2e"), num(c["first_above_tolerance"], ".2f", "never"),
             "yes" if c["within_tolerance"] else "**no**", num(c["replay_max_thrust_difference"], ".1e"),
             "none" if not c["configuration_problems"] else "; ".join(c["configuration_problems"])]
            for c in v["cases"]]  # fmt: skip
    header = ["scene", "controller", "preset", "max abs position diff. [m]", "max abs attitude diff. [rad]",
              f"first t above {g(v['tolerance'])} [s]", "within", "replay [N, N m]", "configuration"]  # fmt: skip
    parts = [fill("verification", rtol=g(v["rtol"]), atol=g(v["atol"]), table=table(header, rows))]
    if v["relay"]:
        facts = claims["facts"]
        rows = []
        for r in v["relay"]:
            h, cm, rm = r["horizon"], r["cosim_metrics"], r["reference_metrics"]
            rows.append(
                [
                    str(r["scene"]),
                    r["controller"],
                    r["preset"],
                    num(h.get("1"), ".2f", "never"),
                    num(h.get("4"), ".2f", "never"),
                    g(r["horizon_required"]),
                    num(r["reference_drift"], ".2e"),
                    num(r["reference_drift_first_above"], ".2f", "never"),
                    f"{num(r['local_position'], '.1e')} / {num(r['local_attitude'], '.1e')}",
                    f"{num(cm['position.iae'], '.4g')} / {num(rm['position.iae'], '.4g')}",
                    f"{num(cm['position.final_rms'], '.3g')} / {num(rm['position.final_rms'], '.3g')}",
                ]
            )
        header = ["scene", "controller", "preset", f"{g(v['tolerance'])} kept until [s], 1 RK4 substep",
                  "... 4 substeps", "required [s]", "reference vs tight reference: max diff. [m, rad]",
                  f"... first t above {g(v['tolerance'])} [s]", "max one-step error pos. [m] / att. [rad]",
                  "position IAE co-sim / ref. [m s]", "final-20 s RMS co-sim / ref. [m]"]  # fmt: skip
        parts.append(fill("verification_relay", ratio=_ratio(claims), nu_d=g(facts["dlismc_nu_d_max_linear"]),
                          kp_y=g(facts["dlpid_paper"]["Kp_y"]), kp_v=g(facts["dlpid_paper"]["Kp_v"]),
                          tight_rtol=g(v["tight_rtol"]), tight_atol=g(v["tight_atol"]), tight_steps=v["tight_steps"],
                          tolerance=g(v["tolerance"]), table=table(header, rows)))  # fmt: skip
    for o in v["order"]:
        what = ", ".join(f"{k} = {val:g}" for k, val in o["parameters"].items()) or "the nominal plant"
        parts.append(fill(
            "verification_order", controller=o["controller"], preset=o["preset"], scene=o["scene"], what=what,
            errors=", ".join(f"{s} substep(s): {num(e, '.3e')}" for s, e in zip(o["substeps"], o["errors"],
                                                                                strict=True)),
            ratios=", ".join(num(r, ".1f") for r in o["ratios"]),
            successive=", ".join(num(r, ".1f") for r in o["successive_ratios"]),
            tight_rtol=g(v["tight_rtol"]), tight_steps=v["tight_steps"],
            reference_error=num(o["reference_error"], ".1e"),
            explanation=phrase("order_smooth" if o["parameters"] else "order_nominal"),
        ))  # fmt: skip
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------------ convergence
def _convergence(claims) -> str:
    grid = claims["definitions"]
    parts = [fill("convergence", default_definition=_definition(grid["default"]),
                  n_definitions=len(grid["definitions"]))]  # fmt: skip
    for preset in PRESETS:
        rows = []
        for e in claims["convergence"]:
            if e["preset"] != preset:
                continue
            rows.append([str(e["scene"]), e["axis"], e["baseline"], pct(e["paper"]), num(e["t_dlismc"], ".2f"),
                         num(e["t_baseline"], ".2f"), pct(e["ours"], e["bound"]), _outcomes(e), e["verdict"],
                         e["why"]])  # fmt: skip
        header = ["scene", "axis", "DLISMC vs", "paper", "t_conv DLISMC [s]", "t_conv baseline [s]", "ours",
                  "outcomes over the grid", "verdict", "why"]  # fmt: skip
        parts.append(fill("convergence_table", preset=preset, table=table(header, rows)))
    return "\n\n".join(parts)


def _outcomes(e: Mapping[str, Any]) -> str:
    """The tally of a claim's outcomes over the counted definitions, and those of the degenerate ones beside."""
    text = tally(e["counts"])
    if e.get("degenerate"):
        text += f"; degenerate (first entry, dwell 0): {tally(_count(e['degenerate']))}"
    return text


def _count(outcomes: Mapping[str, str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for o in outcomes.values():
        out[o] = out.get(o, 0) + 1
    return out


def _thrust(claims) -> str:
    c = claims["criteria"]
    rows = [[e["preset"], str(e["scene"]), e["controller"], e["gains"], num(e["max_commanded"], ".1f"),
             num(e["max_applied"], ".1f"), num(100 * e["saturated_fraction"], ".1f"),
             num(None if e["saturated_after_transient"] is None else 100 * e["saturated_after_transient"], ".1f"),
             num(e["jumps_per_s"], ".2f"), num(e.get("oscillation"), ".2f"), num(e["within_limit"]),
             num(e["smooth"]), e["verdict"] if own_gains(e) else f"{e['verdict']} (the `{e['gains']}` run)"]
            for e in claims["thrust"]]  # fmt: skip
    header = ["preset", "scene", "controller", "gains", "max abs commanded [N, N m]", "max abs applied [N, N m]",
              "time at limit, whole run [%]", "... after transient [%]", "jumps per s", "fast part RMS [N, N m]",
              "within +-200", "smooth", "verdict"]  # fmt: skip
    return fill("thrust", statement=claims["paper"]["statements"]["thrust"], transient=g(c["transient_fraction"]),
                jump=g(c["jump_fraction"] * 100), smooth_sat=g(c["smooth_saturated_fraction"] * 100),
                smooth_jumps=g(c["smooth_jumps_per_s"]), window=g(c["oscillation_window"]),
                smooth_fast=g(c["smooth_oscillation"] * 100), table=table(header, rows),
                figure=claims["extra_figures"]["chattering"])  # fmt: skip


def _roll(claims) -> str:
    st = claims["paper"]["statements"]
    rows = []
    for e in claims["roll_verdicts"]:
        if e["claim"].startswith("compensation"):
            detail = f"change {e['change']:+.1f} % (noise floor {e['noise_margin']:.2g} %)"
            outcomes = "-"
        else:
            detail = (
                f"stabilised: {num(e['stabilised'])}, without torque: {num(e['stabilised_without_torque'])}"
                if e["controller"] == "dlpid"
                else f"stabilised: {num(e['stabilised'])}"
            )
            outcomes = _outcomes(e)
        rows.append([e["claim"], e["preset"], str(e["scene"]), e["mode"], "on" if e["compensation"] else "off",
                     num(e["roll_rms"], ".3g"), num(e["roll_final_rms"], ".3g"), detail, outcomes, e["verdict"],
                     e["why"]])  # fmt: skip
    header = [
        "claim",
        "preset",
        "scene",
        "reaction torque",
        "compensation",
        "roll RMS [rad]",
        "final-20 s roll RMS [rad]",
        "default definition",
        "outcomes over the grid",
        "verdict",
        "why",
    ]
    ablation_rows = []
    for e in claims["roll"]:
        change = num(e["compensation_change"], "+.1f") + " %" if e["compensation_change"] is not None else "n/a"
        ablation_rows.append([_label(e["controller"]), e["preset"], str(e["scene"]), e["mode"],
                              num(e["roll_rms_off"], ".3g"), num(e["roll_rms_on"], ".3g"), change,
                              num(e["roll_final_rms_off"], ".3g"), num(e["roll_final_rms_on"], ".3g"),
                              f"{num(e['stabilised_off'])} / {num(e['stabilised_on'])}",
                              num(e["reaction_torque_max_off"], ".2f")])  # fmt: skip
    ablation_header = ["controller", "preset", "scene", "reaction torque", "roll RMS, comp. off [rad]",
                       "... on [rad]", "change", "final-20 s roll RMS off [rad]", "... on [rad]",
                       "stabilised off / on", "max abs T_f (comp. off) [N m]"]  # fmt: skip
    figures = "\n\n".join(f"![roll error with and without compensation]({p})" for p in claims["extra_figures"]["roll"])
    bands = claims["definitions"]["bands"]
    return fill("roll", roll_statement=st["roll"], compensation_statement=st["compensation"],
                angular_bands=", ".join(g(b * ANGULAR_PER_METRE) for b in bands),
                min_reduction=g(claims["criteria"]["compensation_min_reduction"]), table=table(header, rows),
                ablation_table=table(ablation_header, ablation_rows), figures=figures)  # fmt: skip


def _robustness(claims) -> str:
    d = claims["ablation_design"]
    robustness = claims["robustness"]
    groups = sorted({(e["controller"], e["preset"], e["side"]) for e in robustness},
                    key=lambda k: (list(CONTROLLERS).index(k[0]), k[1], k[2]))  # fmt: skip
    rows = []
    for controller, preset, side in groups:
        for scene in SCENES:
            es = [e for e in robustness if (e["controller"], e["preset"], e["side"], e["scene"]) ==
                  (controller, preset, side, scene)]  # fmt: skip
            if not es:
                continue
            worst = max(es, key=lambda e: e["ratio"])
            rows.append([_label(controller), preset, side, str(scene), num(es[0]["position_final_rms_nominal"], ".3g"),
                         f"{num(worst['ratio'], '.2f')} ({worst['group'].split(' (')[0]} x{worst['factor']:g})",
                         tally(verdict_counts(es))])  # fmt: skip
    header = ["controller", "gains", "side", "scene", "nominal final-20 s RMS [m]",
              "worst ratio perturbed / nominal", "verdicts of the 6 perturbed runs"]  # fmt: skip
    comparisons = [[e["presets"], str(e["scene"]), e["baseline"],
                    "; ".join(f"{k.split(' (')[0]} x{k.rsplit('x', 1)[1]}: {a:.2f} / {b:.2f}"
                              for k, (a, b) in e["ratios"].items()),
                    tally(e["counts"]), e["verdict"]] for e in claims["robustness_comparisons"]]  # fmt: skip
    comparison_header = ["presets", "scene", "DLISMC vs", "ratio DLISMC / baseline per perturbation",
                         "outcomes", "verdict"]  # fmt: skip
    runs = [
        [
            _label(e["controller"]),
            e["preset"],
            str(e["scene"]),
            e["side"],
            e["group"],
            f"{e['factor']:g}",
            num(e["position_final_rms"], ".3g"),
            num(e["position_final_rms_nominal"], ".3g"),
            num(e["ratio"], ".2f"),
            num(e["roll_rms"], ".4f"),
            num(e["roll_rms_nominal"], ".4f"),
            e["verdict"],
        ]
        for e in robustness
    ]
    runs_header = [
        "controller",
        "gains",
        "scene",
        "side",
        "parameters scaled",
        "factor",
        "final-20 s RMS [m]",
        "nominal [m]",
        "ratio",
        "roll RMS [rad]",
        "nominal [rad]",
        "verdict",
    ]
    text = fill("robustness", statement=claims["paper"]["statements"]["robustness"],
                factors=", ".join(g(f) for f in d["model_factors"]), groups="; ".join(d["model_groups"]),
                factor=g(claims["criteria"]["robust_final_rms_factor"]), table=table(header, rows),
                comparisons=table(comparison_header, comparisons), runs=table(runs_header, runs))  # fmt: skip
    return text + "\n\n" + _monte_carlo(claims) + "\n\n" + _monte_carlo_wide(claims)


MC_NAMES = {"position.iae": "position IAE [m s]", "position.final_rms": "final-20 s RMS e_pos [m]",
            "phi.rmse": "roll RMS [rad]", "phi.final_rms": "final-20 s roll RMS [rad]"}  # fmt: skip


def _ci(value: float | None, ci: Sequence[float | None], spec: str = ".4g") -> str:
    return f"{num(value, spec)} [{num(ci[0], spec)}, {num(ci[1], spec)}]"


def _sensitivity(claims) -> str:
    sens = claims.get("sensitivity") or {}
    if not sens.get("present"):
        return fill("sensitivity_missing")
    kinds = list(CONTROLLERS)
    rows = []

    def cell(r: Mapping[str, Any], k: str, values: Mapping[str, Any], spec: str) -> str:
        return num(values[k], spec) + ("" if r["applies"][k] or r["variation"] == "nominal" else " (nominal)")

    for r in sens["rows"]:
        rows.append([r["variation"], str(r["scene"]), *(cell(r, k, r["final_rms"], ".3g") for k in kinds),
                     num(r["edge"], ".2f"), *(cell(r, k, r["roll_final_rms"], ".3g") for k in kinds),
                     ", ".join(_label(k) for k in kinds if not r["roll_converges"][k]) or "none",
                     num(max(v for v in r["reaction_torque_max"].values() if v is not None), ".2f")])  # fmt: skip
    v = claims["facts"]["vehicle"]
    header = ["variation", "scene", *(f"final-20 s RMS e_pos [m], {_label(k)}" for k in kinds),
              "DLISMC / best baseline", *(f"final-20 s roll RMS [rad], {_label(k)}" for k in kinds),
              "roll not converged", "max abs T_f [N m]"]  # fmt: skip
    return fill(
        "sensitivity",
        preset=sens["preset"],
        bound=num(v["reaction_torque_bound"], ".3g"),
        restoring=num(v["restoring_moment"], ".4g"),
        table=table(header, rows),
    )


def _monte_carlo_wide(claims) -> str:
    mc, study = claims.get("monte_carlo_wide"), claims.get("monte_carlo_wide_study")
    if not mc or not mc["present"]:
        return fill("monte_carlo_wide_missing",
                    reason=claims["generated"].get("monte_carlo_wide_reason") or "no results file")  # fmt: skip
    rows = [[e["case"], f"{e['completed']} / {e['samples']}", *(_ci(e[m]["median"], e[m]["ci"]) for m in MC_NAMES)]
            for e in mc["cases"]]  # fmt: skip
    comparisons = [[str(c["scene"]), f"DLISMC vs {c['baseline']}", MC_NAMES[c["metric"]], str(c["draws"]),
                    f"{c['better']} / {c['worse']} / {c['tied']}",
                    _ci(None if c["win_rate"] is None else 100 * c["win_rate"],
                        [None if x is None else 100 * x for x in c["win_rate_ci"]], ".0f") + " %",
                    _ci(c["median_ratio"], c["median_ratio_ci"], ".3g"), c["verdict"]]
                   for c in mc["comparisons"]]  # fmt: skip
    return fill("monte_carlo_wide", file=study["file"], description=study["study"]["description"],
                completed=mc["completed"], samples=mc["samples"], bootstrap=mc["bootstrap"],
                confidence=g(100 * mc["confidence"]),
                table=table(["case", "completed", *(f"{v}, median [CI]" for v in MC_NAMES.values())], rows),
                comparisons=table(["scene", "comparison", "metric", "realisations", "better / worse / tied",
                                   "DLISMC win rate [CI]", "median ratio DLISMC / baseline [CI]", "verdict"],
                                  comparisons),
                figure=claims["extra_figures"].get("monte_carlo_wide") or "")  # fmt: skip


def _monte_carlo(claims, key: str = "monte_carlo") -> str:
    mc, study = claims.get(key), claims.get(f"{key}_study")
    if not mc or not mc["present"]:
        if key != "monte_carlo":
            return fill("monte_carlo_auto_missing",
                        reason=claims["generated"].get(f"{key}_reason") or "no results file")  # fmt: skip
        return fill("monte_carlo_missing", reason=claims["generated"].get("monte_carlo_reason") or "no results file")
    names = {"position.iae": "position IAE [m s]", "position.final_rms": "final-20 s RMS e_pos [m]",
             "phi.rmse": "roll RMS [rad]", "phi.final_rms": "final-20 s roll RMS [rad]"}  # fmt: skip
    rows = []
    for e in mc["cases"]:
        cells = [e["case"], e["preset"], f"{e['completed']} / {e['samples']}"]
        for m in names:
            q = e[m]
            cells.append(f"{num(q['median'], '.4g')} ({num(q['q1'], '.4g')}-{num(q['q3'], '.4g')})")
        rows.append(cells)
    comparisons = [[f"DLISMC vs {c['baseline']}", names[c["metric"]], str(c["draws"]), str(c["better"]),
                    str(c["worse"]), str(c["tied"]), num(c["noise_margin"], ".2g"), c["verdict"]]
                   for c in mc["comparisons"]]  # fmt: skip
    return fill("monte_carlo" if key == "monte_carlo" else "monte_carlo_auto", file=study["file"],
                description=study["study"]["description"],
                completed=mc["completed"], samples=mc["samples"],
                table=table(["case", "gains", "completed", *names.values()], rows),
                share=g(100 * claims["criteria"]["monte_carlo_share"]),
                comparisons=table(["comparison", "metric", "realisations", "DLISMC better", "worse", "within noise",
                                   "noise floor", "verdict"], comparisons),
                figure=claims["extra_figures"][key])  # fmt: skip


def _ablation(claims) -> str:
    d = claims["ablation_design"]
    entries = sorted((e for e in claims["ablation"] if e["study"] == "reaction_torque"),
                     key=lambda e: (e["controller"], e["preset"], e["scene"], e["factors"]["mode"],
                                    e["factors"]["compensation"]))  # fmt: skip
    rows = [[_label(e["controller"]), e["preset"], str(e["scene"]), e["factors"]["mode"],
             "on" if e["factors"]["compensation"] else "off", num(e["metrics"]["phi.rmse"], ".4f"),
             num(e["metrics"]["position.iae"], ".1f"), num(e["metrics"]["position.final_rms"], ".3f"),
             num(e["metrics"]["reaction_torque.max_abs"], ".2f")] for e in entries]  # fmt: skip
    header = ["controller", "gains", "scene", "mode", "compensation", "roll RMS [rad]", "position IAE [m s]",
              "final-20 s RMS e_pos [m]", "max abs T_f [N m]"]  # fmt: skip
    eps_rows = [
        [
            str(e["scene"]),
            g(e["factor"]),
            num(e["position_iae"], ".3f"),
            num(e["position_final_rms"], ".4f"),
            num(e["roll_rms"], ".4f"),
            num(100 * e["saturated_fraction"], ".1f"),
        ]
        for e in claims["eps"]
    ]
    eps_header = ["scene", "eps factor", "position IAE [m s]", "final-20 s RMS e_pos [m]", "roll RMS [rad]",
                  "time at limit, worst channel [%]"]  # fmt: skip
    return fill(
        "ablation",
        modes=", ".join(d["reaction_torque_modes"]),
        table=table(header, rows),
        eps_factors=", ".join(g(f) for f in d["eps_factors"]),
        eps_table=table(eps_header, eps_rows),
    )


def _multirate(claims) -> str:
    """The controller sampled slower than the plant (issue 12): one row per controller step, and how far the
    slowest rate moves each figure from the fastest's."""
    m = claims.get("multirate")
    if not m:
        return ""
    rows = [[f"{r['controller_step'] * 1e3:.0f}", r["status"], num(r["position.rmse"], ".5f"),
             num(r["position.iae"], ".2f"), num(r["position.final_rms"], ".4f"), num(r["psi.rmse"], ".5f"),
             num(r["tau_u.chattering"], ".1f"), num(r["tau_u.effort"], ".1f"),
             num(100 * r["tau_u.saturated_fraction"], ".2f")] for r in m["runs"]]  # fmt: skip
    header = ["controller step [ms]", "status", "position RMSE [m]", "position IAE [m s]", "final-20 s RMS e_pos [m]",
              "yaw RMSE [rad]", "tau_u total variation [N]", "tau_u effort [N s]", "tau_u at limit [%]"]  # fmt: skip
    fastest, slowest = m["runs"][0], m["runs"][-1]

    def relative(name: str) -> float:
        return 100 * (slowest[name] - fastest[name]) / fastest[name]

    def change(name: str) -> str:
        return f"{relative(name):+.2f} %"

    moved = max(abs(relative(n)) for n in ("position.rmse", "position.final_rms", "tau_u.chattering"))
    reading = phrase("multirate_small" if moved <= MULTIRATE_SMALL else "multirate_large",
                     limit=f"{MULTIRATE_SMALL:g} %")  # fmt: skip

    return fill("multirate", scenario=m["scenario"], plant_ms=f"{m['plant_step'] * 1e3:.0f}",
                steps=", ".join(f"{r['controller_step'] * 1e3:.0f}" for r in m["runs"]), table=table(header, rows),
                slow_ms=f"{slowest['controller_step'] * 1e3:.0f}", fast_ms=f"{fastest['controller_step'] * 1e3:.0f}",
                rmse_change=change("position.rmse"), final_change=change("position.final_rms"),
                chattering_change=change("tau_u.chattering"), reading=reading, figure=m["figure"])  # fmt: skip


def _per_run(claims) -> str:
    parts = [fill("per_run")]
    for preset in PRESETS:
        for scene in SCENES:
            figs = claims["figures"].get(preset, {}).get(str(scene), [])
            rows = []
            for controller in CONTROLLERS.values():
                try:
                    r = _run(claims, preset, scene, controller)
                except KeyError:
                    continue
                mm = r["metrics"]
                sat = max(mm.get(f"tau_{a}.saturated_fraction") or 0.0 for a in AXES)
                force = sum(mm.get(f"tau_{a}.chattering") or 0.0 for a in AXES[:3])
                moment = sum(mm.get(f"tau_{a}.chattering") or 0.0 for a in AXES[3:])
                final = mm.get("position.final_rms")
                rows.append(
                    [
                        controller,
                        r["gains"],
                        r["status"],
                        "yes" if final is not None and final <= claims["definitions"]["tracking_limit"] else "**no**",
                        num(mm.get("x.convergence_time"), ".2f"),
                        num(mm.get("y.convergence_time"), ".2f"),
                        num(mm.get("z.convergence_time"), ".2f"),
                        num(mm.get("position.iae"), ".1f"),
                        num(final, ".3f"),
                        num(mm.get("position.final_max"), ".3f"),
                        num(mm.get("phi.rmse"), ".4f"),
                        num(100 * sat, ".1f"),
                        num(force, ".0f"),
                        num(moment, ".0f"),
                    ]
                )
            header = [
                "controller",
                "gains",
                "status",
                "tracks",
                "t_conv x [s]",
                "t_conv y [s]",
                "t_conv z [s]",
                "position IAE [m s]",
                "final-20 s RMS e_pos [m]",
                "final-20 s max e_pos [m]",
                "roll RMS [rad]",
                "time at limit, worst channel [%]",
                "TV(tau) u, v, w [N]",
                "TV(tau) p, q, r [N m]",
            ]
            links = " | ".join(f"[{Path(p).stem}]({p})" for p in figs) or "(no figures)"
            parts.append(fill("per_run_scene", preset=preset, scene=scene, links=links, table=table(header, rows),
                              trajectory=figs[0] if figs else ""))  # fmt: skip
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------------ not reproduced
def _not_reproduced(claims) -> str:
    """Why we differ from the paper, each reason stated only when the run's numbers show it."""
    items = []
    facts = claims["facts"]
    veh = facts["vehicle"]
    thrust = {(e["preset"], e["scene"], e["controller"]): e for e in claims["thrust"]}
    jump = claims["criteria"]["jump_fraction"] * 100
    for scene in SCENES:
        e, t = thrust.get(("paper", scene, "DLISMC")), thrust.get(("tuned", scene, "DLISMC"))
        if not (e and t) or e["smooth"]:
            continue
        by = e["saturated_after_transient_by_axis"]
        relay = all(x is not None and x > 0.5 for x in (by["u"], by["v"], by["w"]))
        items.append(fill(
            "item_thrust", scene=scene, limit=g(claims["paper"]["thrust_limit"]), sat_u=num(by["u"], ".0%"),
            sat_v=num(by["v"], ".0%"), sat_w=num(by["w"], ".0%"), jump=g(jump), jumps=num(e["jumps_per_s"], ".1f"),
            relay=": " + phrase("item_thrust_relay", ratio=_ratio(claims), nu_d=g(facts["dlismc_nu_d_max_linear"]))
            if relay else "",
            tuned_sat=num(t["saturated_after_transient"], ".0%"), tuned_jumps=num(t["jumps_per_s"], ".2f"),
            tuned_smooth="smooth by our criterion" if t["smooth"] else "not smooth by our criterion either",
        ))  # fmt: skip
    noise = {(e["controller"], e["preset"], e["scene"]): e for e in claims["noise_floor"]}
    for scene in SCENES:
        rows = [e for e in claims["eps"] if e["scene"] == scene]
        if not rows:
            continue
        iae = [e["position_iae"] for e in rows]
        spread = 100 * (max(iae) - min(iae)) / min(iae) if min(iae) > 0 else math.inf
        floor = noise.get(("dlismc", "paper", scene), {}).get("position.iae", {}).get("relative")
        small = floor is not None and spread <= 2 * floor
        conclusion = phrase("eps_small" if small else "eps_large", noise=num(floor, ".2g"))
        items.append(fill("item_eps", scene=scene, factors=", ".join(g(e["factor"]) for e in rows),
                          iae=", ".join(num(x, ".5g") for x in iae), spread=num(spread, ".2f"),
                          conclusion=conclusion))  # fmt: skip
    for scene in SCENES:
        try:
            r = _run(claims, "paper", scene, "DLPID")
        except KeyError:
            continue
        final = r["metrics"].get("position.final_rms")
        if final is None or final <= claims["definitions"]["tracking_limit"]:
            continue
        items.append(fill("item_dlpid", scene=scene, final=num(final, ".3g"),
                          sat=num(r["extras"].get("tau_v.saturated_after_transient"), ".0%"),
                          kp_u=g(facts["dlpid_paper"]["Kp_u"]), m0=g(veh["m0"])))  # fmt: skip
    conv = [e for e in claims["convergence"] if e["verdict"] in ("not reproduced", "depends on the definition")]
    if conv:
        failing: dict[str, int] = {}
        for e in conv:
            for key, outcome in e["outcomes"].items():
                if outcome != "holds":
                    failing[key] = failing.get(key, 0) + 1
        common = sorted(failing.items(), key=lambda kv: (-kv[1], kv[0]))[:3]
        items.append(fill(
            "item_convergence", n=len(conv), total=len(claims["convergence"]),
            list="; ".join(f"{e['preset']} scene {e['scene']} {e['axis']} vs {e['baseline']} ({e['verdict']})"
                           for e in conv),
            common="; ".join(f"{_definition(k)} ({n} of {len(conv)})" for k, n in common),
        ))  # fmt: skip
    rv = [e for e in claims["roll_verdicts"] if e["verdict"] in ("not reproduced", "depends on the definition")]
    if rv:
        measured = max((e["reaction_torque_max_off"] or 0.0) for e in claims["roll"] if e["mode"] == "propeller")
        items.append(fill(
            "item_roll", n=len(rv), list="; ".join(f"{e['claim']} (scene {e['scene']}, {e['mode']} torque, "
                                                   f"`{e['preset']}`: {e['verdict']})" for e in rv),
            bound=f"{veh['reaction_torque_bound']:.2f}", measured=f"{measured:.2f}",
            restoring=f"{veh['restoring_moment']:.1f}",
            static=f"{veh['reaction_torque_bound'] / veh['restoring_moment']:.3f}",
        ))  # fmt: skip
    rb = [e for e in claims["robustness"] if e["verdict"] == "not reproduced"]
    if rb:
        items.append(fill("item_robustness", n=len(rb), list="; ".join(
            f"{_label(e['controller'])} `{e['preset']}` scene {e['scene']}, {e['side']} {e['group'].split(' (')[0]} "
            f"x{e['factor']:g} ({e['position_final_rms']:.3g} m against {e['position_final_rms_nominal']:.3g} m)"
            for e in rb)))  # fmt: skip
    for key in ("monte_carlo", "monte_carlo_auto"):
        mc = [c for c in (claims.get(key) or {}).get("comparisons", []) if c["verdict"] != "reproduced"]
        if mc:
            items.append(fill("item_monte_carlo", presets=_monte_carlo_presets(claims, key), list="; ".join(
                f"vs {c['baseline']}, {c['metric']}: better in {c['better']} of {c['draws']}, worse in {c['worse']} "
                f"({c['verdict']})" for c in mc)))  # fmt: skip
    return fill("not_reproduced", items="\n".join(items) or "- nothing")
