"""The project documents itself: docs/MODEL.md and docs/INTERFACES.md are current, and every reference in
the repository (Markdown links with their anchors, cited file paths, MODEL.md section numbers) resolves
inside the project. A user who clones it has nothing else."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from auv_cosim import model_docs

ROOT = Path(__file__).resolve().parent.parent
TEXT = (".md", ".py", ".toml", ".c", ".h", ".txt", ".cfg", ".ssd", ".ssv", ".json", "")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
ROOTS = ("docs", "auv_core", "auv_cosim", "orchestrator", "fmus", "tests", "systems", "studies", "benchmarks",
         "examples")  # fmt: skip
CITED = re.compile(r"(?<![\w/.-])((?:" + "|".join(ROOTS) + r")/[\w./-]*\w\.(?:md|py|toml|ssd|ssv|csv|json|png|c|h))\b")
SECTION = re.compile(r"MODEL\.md,?\s+(?:sections?\s+)?(\d+(?:\.\d+)?(?:\s*(?:,|-|and|/)\s*\d+(?:\.\d+)?)*)")
BARE = re.compile(r"(?<![\w/\"'])(?:MODEL|INTERFACES)\.md")  # not docs/MODEL.md, not a file name in quotes
TEMPLATES = ROOT / "auv_cosim" / "verification" / "templates"
OUTSIDE = re.compile(r"\.\./" + "shared|shared/" + "spec")  # split so that this file does not match itself


def tracked_files() -> list[Path]:
    """The repository's text files: git's list in a checkout, else every file outside build and venv."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        files = [ROOT / line for line in out.splitlines()]
    except (OSError, subprocess.CalledProcessError):
        files = [p for p in ROOT.rglob("*") if not {".git", ".venv", "build", "results"} & set(p.parts)]
    return [p for p in files if p.is_file() and p.suffix in TEXT and p.stat().st_size < 2_000_000]


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(markdown: Path) -> set[str]:
    return {slug(m.group(1)) for m in re.finditer(r"^#+ (.+)$", markdown.read_text(), re.M)}


def model_sections() -> set[str]:
    """Section numbers of docs/MODEL.md: "1" ... "9", "7.1", "8.10" ..."""
    return set(re.findall(r"^#+ (\d+(?:\.\d+)?)\.? ", (ROOT / "docs" / "MODEL.md").read_text(), re.M))


def check_links(path: Path, text: str, base: Path) -> list[str]:
    """Broken relative links of a Markdown text (files, and anchors into Markdown files)."""
    bad = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        resolved = (base / file) if file else path
        if not resolved.exists():
            bad.append(f"{path}: link {target}: no {resolved}")
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            bad.append(f"{path}: link {target}: no heading #{anchor} in {resolved.name}")
    return bad


@pytest.fixture(scope="module")
def files() -> dict[Path, str]:
    return {p: p.read_text(errors="replace") for p in tracked_files()}


def test_the_generated_tables_of_model_and_interfaces_are_current(fmu_paths, c_fmus):
    for path, text in model_docs.documents().items():
        assert path.read_text() == text, f"{path} is stale: run `python -m auv_cosim.model_docs`"


def test_the_model_documents_its_stand_in_vehicle_with_sources_and_every_preset():
    from auv_core.params import vehicle_preset

    text = (ROOT / "docs" / "MODEL.md").read_text()
    assert set(model_docs.VEHICLE_SOURCES) == set(vehicle_preset().as_dict())
    for name in vehicle_preset().as_dict():
        assert f"| `{name}` |" in text, name
    for table in ("dlismc", "pid", "dlpid", "vehicle", "disturbance", "scenes", "options"):
        assert f"<!-- generated: {table} -->\n|" in text, table


def test_every_relative_link_of_every_markdown_file_resolves_with_its_anchor(files):
    bad = []
    for path, text in files.items():
        if path.parent == TEMPLATES:  # a template's links resolve where it is rendered: docs/
            bad += check_links(path, re.sub(r"\]\([^)]*\$[^)]*\)", "]()", text), ROOT / "docs")
        elif path.suffix == ".md":
            bad += check_links(path, text, path.parent)
    assert not bad, "\n".join(bad)


def test_every_cited_project_path_exists(files):
    bad = []
    for path, text in files.items():
        if path.suffix == ".md":  # a fenced block is an example (an error message, a listing), not a citation
            text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
        bad += [f"{path.relative_to(ROOT)}: {cited}" for cited in CITED.findall(text) if not (ROOT / cited).exists()]
    assert not bad, "\n".join(bad)


def test_every_cited_section_of_model_md_exists(files):
    sections = model_sections()
    assert {"1", "3", "6", "7.1", "7.3", "8.7", "8.10", "9", "9.1"} <= sections
    bad = []
    for path, text in files.items():
        for m in SECTION.finditer(text):
            for number in re.findall(r"\d+(?:\.\d+)?", m.group(1)):
                if number not in sections:
                    bad.append(f"{path.relative_to(ROOT)}: {m.group(0)!r}: MODEL.md has no section {number}")
    assert not bad, "\n".join(bad)


def test_no_reference_leaves_the_project(files):
    bad = []
    for path, text in files.items():
        rel = path.relative_to(ROOT)
        for n, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                bad.append(f"{rel}:{n}: {line.strip()}")
            # Outside docs/ a bare MODEL.md resolves nowhere: it must say docs/MODEL.md (or link to it). The
            # FMUs' description attributes are the one exception (fmus/ is another task's; see the report).
            if rel.parts[0] == "docs" or path.parent == TEMPLATES or path == Path(__file__):
                continue  # docs/ and the report's template (rendered into docs/) cite MODEL.md relatively
            if BARE.search(line) and not (rel.parts[0] == "fmus" and line.strip().startswith("description = ")):
                bad.append(f"{rel}:{n}: bare reference: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_a_broken_link_a_missing_anchor_and_a_missing_section_are_caught(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n[ok](page.md#title) [gone](nothing.md) [anchor](page.md#missing)\n")
    bad = check_links(page, page.read_text(), tmp_path)
    assert len(bad) == 2 and "nothing.md" in bad[0] and "#missing" in bad[1]
    assert [m.group(1) for m in SECTION.finditer("see docs/MODEL.md sections 7.1-7.3 and MODEL.md 8.10")] == [
        "7.1-7.3", "8.10"]  # fmt: skip
    assert slug("7.3 DLPID (dual loop, Table 2)") == "73-dlpid-dual-loop-table-2"


def test_the_readmes_table_of_command_times_is_the_rendering_of_the_measurements():
    """README's times come from benchmarks/commands.py (issue 26): the table is what its measurements render to."""
    import importlib.util
    import json
    import sys

    spec = importlib.util.spec_from_file_location("commands_benchmark", ROOT / "benchmarks" / "commands.py")
    commands = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = commands  # its dataclasses look their module up there
    spec.loader.exec_module(commands)
    data = json.loads((ROOT / "benchmarks" / "commands.json").read_text())
    readme = (ROOT / "README.md").read_text()
    labels = data[commands.README_LABELS]
    assert readme == commands.with_table(readme, commands.table(data, labels)), "run benchmarks/commands.py --table"
    shown = {c.name for c in commands.COMMANDS if any(c.name in data[label] for label in labels)}
    assert {"build", "run", "compare", "plot", "animate", "sweep", "tune"} <= shown
