"""The generated tables of docs/MODEL.md and docs/INTERFACES.md: from the data files, ``auv_core`` and the
built FMUs, so the documentation cannot drift from what runs.

A generated region of a document is everything between ``<!-- generated: NAME -->`` and
``<!-- end generated -->``; :func:`update` replaces it with table NAME and leaves the prose alone.
``python -m auv_cosim.model_docs`` rewrites both documents (building the FMUs first if needed);
``--check`` only says whether they are current (exit status 1 if not). ``tests/test_docs.py`` runs the
check.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from auv_core.names import AXES, COORDINATES

from .project import DOCS_DIR, FMU_BUILD_DIR

MODEL = DOCS_DIR / "MODEL.md"
INTERFACES = DOCS_DIR / "INTERFACES.md"
REGION = re.compile(r"(<!-- generated: (\w+) -->\n)(.*?)(<!-- end generated -->)", re.S)

VEHICLE_SOURCES = {
    "m0": "surge mass incl. added mass (m - X_udot) of the Do-Jiang-Pan AUV",
    "Ixx": "assumed",
    "Iyy": "Do-Jiang-Pan AUV",
    "Izz": "Do-Jiang-Pan AUV",
    "zG": "assumed (REMUS 100: 0.0196 m)",
    "dt1": "Do-Jiang-Pan AUV, surge; used on u, v, w",
    "dt2": "Do-Jiang-Pan AUV, surge; used on u, v, w",
    "d1": "Do-Jiang-Pan AUV, yaw; used on p, q, r",
    "d2": "Do-Jiang-Pan AUV, yaw; used on p, q, r",
    "K_T": "REMUS 100 propeller (Wageningen B3) of Fossen's PythonVehicleSimulator",
    "K_Q": "REMUS 100 propeller (Wageningen B3) of Fossen's PythonVehicleSimulator",
    "D_p": "REMUS 100 propeller of Fossen's PythonVehicleSimulator",
    "sigma": "assumed",
    "rho": "sea water",
    "g": "standard",
    "tau_max": "paper, Section 4.1",
    "c_cor": "docs/MODEL.md 8.4",
    "reaction_torque_mode": "docs/MODEL.md section 3",
}
"""Where each stand-in value comes from (the paper's own vehicle data are unpublished)."""

FMUS = ("AuvPlant", "Disturbance", "DisturbanceC", "Reference", "DlismcController", "PidController",
        "DlpidController")  # fmt: skip


def _cell(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value).replace("|", "\\|")


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _unit(doc: str) -> tuple[str, str]:
    """(what, unit) of a parameter description ``"what [unit]"``."""
    m = re.match(r"(.*?)\s*\[([^\]]*)\]\s*$", doc)
    return (m.group(1), m.group(2)) if m else (doc, "")


# ----------------------------------------------------------------------------------------- docs/MODEL.md
def vehicle_table() -> str:
    from auv_core.params import PARAMETER_DOC, vehicle_preset

    v = vehicle_preset("standin").as_dict()
    rows = []
    for name, value in v.items():
        what, unit = _unit(PARAMETER_DOC[name])
        rows.append([f"`{name}`", value, unit or "-", what, VEHICLE_SOURCES[name]])
    return _table(["symbol", "value", "unit", "what", "source"], rows)


def disturbance_table() -> str:
    from auv_core.names import FORCE_UNITS
    from auv_core.params import load_toml

    d = load_toml("disturbances.toml")["paper"]
    rows = [[a, d[a].get("amplitude", 0.0), FORCE_UNITS[a].replace(".", " "), d[a].get("omega", 0.0),
             d[a].get("phase", 0.0)] for a in AXES]  # fmt: skip
    return _table(["axis", "amplitude A", "unit", "omega [rad/s]", "phase [rad]"], rows)


def scenes_table() -> str:
    from auv_core.names import COORDINATE_UNITS
    from auv_core.params import load_toml

    scenes = load_toml("scenes.toml")["scene"]
    rows = []
    for c in COORDINATES:
        row = [c, COORDINATE_UNITS[c]]
        for k in sorted(scenes):
            terms = scenes[k][c]
            row.append(", ".join(f"{name} {_cell(float(value))}" for name, value in terms.items()) or "0")
        rows.append(row)
    return _table(["coordinate", "unit", *(scenes[k]["description"] for k in sorted(scenes))], rows)


def _preset_parameters(kind: str) -> tuple[dict[str, dict], list[str]]:
    from auv_core.control.presets import available_presets, controller_preset

    presets = available_presets(kind)
    return {p: controller_preset(kind, p) for p in presets}, presets


def options_table() -> str:
    from auv_core.control.presets import parameter_specs

    rows = []
    for kind in ("dlismc", "pid", "dlpid"):
        values, presets = _preset_parameters(kind)
        for spec in parameter_specs(kind):
            if spec.rule == "model" or re.fullmatch(r"(alpha1|alpha2|eps|Kp|Ki|Kd)_\w+", spec.name):
                continue
            what, unit = _unit(spec.description)
            per = {p: _cell(values[p][spec.name]) for p in presets}
            value = (
                next(iter(per.values()))
                if len(set(per.values())) == 1
                else ", ".join(f"{p}: {v}" for p, v in per.items())
            )
            rows.append([kind, f"`{spec.name}`", value, unit or "-", what])
    return _table(["controller", "option", "value (every preset)", "unit", "what"], rows)


def _gain_table(kind: str, prefixes: Sequence[str], names: Sequence[str]) -> str:
    values, presets = _preset_parameters(kind)
    rows = [[n, *(values[p][f"{g}_{n}"] for p in presets for g in prefixes)] for n in names]
    return _table(["coordinate / axis", *(f"{g} ({p})" for p in presets for g in prefixes)], rows)


def dlismc_table() -> str:
    return _gain_table("dlismc", ("alpha1", "alpha2", "eps"), (*COORDINATES, *AXES))


def pid_table() -> str:
    return _gain_table("pid", ("Kp", "Ki", "Kd"), COORDINATES)


def dlpid_table() -> str:
    return _gain_table("dlpid", ("Kp", "Ki", "Kd"), (*COORDINATES, *AXES))


# ------------------------------------------------------------------------------------- docs/INTERFACES.md
def fmu_tables(build_dir: Path = FMU_BUILD_DIR) -> str:
    """Per FMU of :data:`FMUS` (read from ``build_dir``): its identity, every variable with causality,
    variability, type, start value, unit and description, and the feedthrough of every output."""
    from fmpy import read_model_description

    parts = []
    for name in FMUS:
        path = build_dir / f"{name}.fmu"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: not built (auv-cosim build)")
        md = read_model_description(str(path))
        parts.append(f"### `{name}.fmu`\n\n{md.description or ''}\n\nFMI {md.fmiVersion} co-simulation, model "
                     f"identifier `{md.coSimulation.modelIdentifier}`, generated by {md.generationTool or '-'}; "
                     f"{len(md.modelVariables)} variables.")  # fmt: skip
        rows = []
        for v in md.modelVariables:
            what, unit = _unit(v.description or "")
            rows.append([f"`{v.name}`", v.causality, v.variability, v.type, "" if v.start is None else v.start,
                         v.unit or unit or "-", what])  # fmt: skip
        parts.append(_table(["variable", "causality", "variability", "type", "start", "unit", "description"], rows))
        feed = []
        for out in md.outputs:
            deps = out.dependencies or []
            feed.append([f"`{out.variable.name}`", ", ".join(f"`{d.name}`" for d in deps) or "none (no feedthrough)"])
        parts.append("Feedthrough (ModelStructure: the inputs each output depends on at the same instant):\n\n"
                     + _table(["output", "depends on"], feed))  # fmt: skip
    return "\n\n".join(parts)


MODEL_TABLES: dict[str, Callable[[], str]] = {
    "vehicle": vehicle_table, "disturbance": disturbance_table, "scenes": scenes_table, "options": options_table,
    "dlismc": dlismc_table, "pid": pid_table, "dlpid": dlpid_table,
}  # fmt: skip


def update(text: str, tables: Mapping[str, Callable[[], str]], where: str = "") -> str:
    """``text`` with every generated region replaced by its table; a region without a table is an error."""
    seen = set()

    def replace(m: re.Match) -> str:
        name = m.group(2)
        if name not in tables:
            raise KeyError(f"{where}: no table {name!r} for the generated region (have: {', '.join(tables)})")
        seen.add(name)
        return f"{m.group(1)}{tables[name]()}\n{m.group(4)}"

    out = REGION.sub(replace, text)
    missing = set(tables) - seen
    if missing:
        raise KeyError(f"{where}: no generated region for {', '.join(sorted(missing))}")
    return out


def documents(build_dir: Path = FMU_BUILD_DIR) -> dict[Path, str]:
    """Both documents as they should read."""
    return {
        MODEL: update(MODEL.read_text(), MODEL_TABLES, str(MODEL)),
        INTERFACES: update(INTERFACES.read_text(), {"fmus": lambda: fmu_tables(build_dir)}, str(INTERFACES)),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m auv_cosim.model_docs", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that the documents are current")
    args = parser.parse_args(argv)
    if not args.check:
        from fmus.build import build_all
        from fmus.build_c import build_c_fmus

        build_all(FMU_BUILD_DIR, log=None)
        build_c_fmus(FMU_BUILD_DIR, log=None)
    stale = []
    for path, text in documents().items():
        if path.read_text() != text:
            stale.append(path)
            if not args.check:
                path.write_text(text)
    for path in stale:
        print(f"{'stale' if args.check else 'wrote'}: {path}")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
