"""The paper's block diagram as SSP files: ``systems/<controller>.ssd`` and ``systems/parameters/*.ssv``.

The ``.ssd`` files are data that users edit (swap a block by changing a component's ``source``); this
module wrote them once and writes fresh copies on request (``auv-cosim systems``: into ``results/systems``;
``--refresh`` rewrites the committed ones). The controller presets'
``.ssv`` files are generated from ``auv_core/data/controllers.toml``, their one source, and a test checks
that the committed files are current. Every component declares its connectors (name, kind, type), read from its
FMU's modelDescription (:func:`orchestrator.ssp_archive.fmu_connectors`), so that a file is complete on its own
as other SSP tools (libcosim, pyssp-standard) need it.

``systems/c/`` holds the same closed loops on the C twins of the FMUs (docs/C_FMU.md): ``<controller>.ssd``
all in C, ``<controller>_c_plant.ssd`` a C plant under the Python controller and ``<controller>_c_controller.ssd``
the C controller on the Python plant, with a copy of the parameter sets in ``systems/c/parameters/`` so that
the folder works wherever ``systems/`` does (``compare --systems systems/c``, the presets' naming convention).
``systems/c3/`` holds the all-C closed loops on the FMI 3.0 twins (``AuvPlantC3.fmu``, ...) the same way.
"""

from __future__ import annotations

from pathlib import Path

from auv_core.control.registry import controllers
from auv_core.names import AXES, COORDINATES
from orchestrator import DEFAULT_ALGORITHM, SystemFileError, write_ssd, write_ssv
from orchestrator.ssp_archive import fmu_connectors

CONTROLLER_FMUS = {kind: entry.fmu_file for kind, entry in controllers().items()}
"""Each registered controller's FMU (auv_core/data/controllers.toml): one closed loop ``<kind>.ssd`` each."""
C_CONTROLLERS = tuple(kind for kind, entry in controllers().items() if entry.c_twin)
"""The controllers with a C twin: their loops on the C twins are in systems/c/."""
FMU_DIR = "../build/fmus"
COMPONENT_FMUS = {"plant": "AuvPlant", "disturbance": "Disturbance", "reference": "Reference"}
"""The FMU (model identifier) of each component but the controller; a C twin's identifier adds ``C``."""
C_SYSTEMS = "c"
"""The folder of ``systems/`` with the closed loops on the C twins."""
MIXED_C_SYSTEMS = {"c_plant": ("plant",), "c_controller": ("controller",)}
"""The mixed closed loops of systems/c/: file suffix -> the components that are C twins."""
C3_SYSTEMS = "c3"
"""The folder of ``systems/`` with the closed loops on the FMI 3.0 C twins (identifier + ``C3``)."""


def paper_connections() -> list[tuple[str, str, str, str]]:
    """Figure 6 of the paper: reference and plant feed the controller, controller and disturbance the plant."""
    links = [("disturbance", f"tau_d_{a}", "plant", f"tau_d_{a}") for a in AXES]
    links += [("controller", f"tau_{a}", "plant", f"tau_{a}") for a in AXES]
    links += [("plant", n, "controller", n) for n in (*COORDINATES, *AXES)]
    for suffix in ("", "_dot", "_ddot"):
        links += [("reference", f"{c}_d{suffix}", "controller", f"{c}_d{suffix}") for c in COORDINATES]
    return links


def component_connectors(path: Path, components: dict[str, str]) -> dict[str, list[tuple[str, str, str]]]:
    """Each component's connectors from its FMU (``components``: name -> source relative to ``path``'s folder);
    the FMUs must be built."""
    out = {}
    for name, source in components.items():
        fmu = (path.parent / source).resolve()
        if not fmu.is_file():
            raise SystemFileError(f"FMU {source} ({fmu}) not found: build the FMUs first (auv-cosim build)", file=path,
                                  component=name)  # fmt: skip
        out[name] = fmu_connectors(fmu)
    return out


def write_paper_system(
    path: Path,
    controller: str,
    fmu_dir: str = FMU_DIR,
    in_c: tuple[str, ...] = (),
    name: str | None = None,
    c_suffix: str = "C",
) -> None:
    """The closed loop of Figure 6 with ``controller``; the components named in ``in_c`` are C twins (their
    identifier + ``c_suffix``: ``C`` for FMI 2.0, ``C3`` for FMI 3.0)."""
    identifiers = {**COMPONENT_FMUS, "controller": CONTROLLER_FMUS[controller].removesuffix(".fmu")}
    components = {comp: f"{fmu_dir}/{fmu}{c_suffix if comp in in_c else ''}.fmu" for comp, fmu in identifiers.items()}
    write_ssd(
        path,
        name or f"auv_{controller}",
        components,
        paper_connections(),
        parameter_sources={"": ["parameters/scene1.ssv", f"parameters/{controller}_paper.ssv"]},
        stop_time=100.0,
        step_size=0.01,
        algorithm=DEFAULT_ALGORITHM,
        connectors=component_connectors(path, components),
    )


def write_parameter_sets(directory: Path) -> list[Path]:
    """Scene selection and every controller preset of controllers.toml as system-level .ssv files."""
    from auv_core.control.presets import available_presets, controller_preset
    from auv_core.params import load_toml
    from auv_core.reference import available_scenes

    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for scene in available_scenes():
        path = directory / f"scene{scene}.ssv"
        paper = " of the paper" if load_toml("scenes.toml")["scene"][str(scene)].get("report") else ""
        write_ssv(path, f"scene{scene}", {"reference.scene": scene}, f"Scene {scene}{paper} (scenes.toml)")
        paths.append(path)
    kinds = C_CONTROLLERS if directory.parent.name in (C_SYSTEMS, C3_SYSTEMS) else tuple(CONTROLLER_FMUS)
    for kind in kinds:
        for preset in available_presets(kind):
            values = controller_preset(kind, preset)
            path = directory / f"{kind}_{preset}.ssv"
            write_ssv(
                path,
                f"{kind}_{preset}",
                {f"controller.{k}": v for k, v in values.items()},
                f"{kind} preset '{preset}', generated from auv_core/data/controllers.toml by `auv-cosim systems`",
            )
            paths.append(path)
    return paths


def write_all_parameter_sets(systems_dir: Path) -> list[Path]:
    """The parameter sets beside both kinds of system: ``parameters/`` and ``c/parameters/`` of ``systems_dir``
    (what :func:`write_all` writes of them)."""
    python = write_parameter_sets(systems_dir / "parameters")
    c = write_parameter_sets(systems_dir / C_SYSTEMS / "parameters")
    return python + c + write_parameter_sets(systems_dir / C3_SYSTEMS / "parameters")


def fmu_dir_for(folder: Path) -> str:
    """The project's ``build/fmus`` as a system file in ``folder`` names it: relative inside the project
    (``../build/fmus`` from ``systems/``), absolute outside it (``auv-cosim systems --dir /elsewhere``)."""
    import os

    from .project import FMU_BUILD_DIR, PROJECT_ROOT

    where = folder.resolve()
    inside = where == PROJECT_ROOT or PROJECT_ROOT in where.parents
    return Path(os.path.relpath(FMU_BUILD_DIR, where) if inside else FMU_BUILD_DIR).as_posix()


def write_c_systems(directory: Path, fmu_dir: str | None = None) -> list[Path]:
    """``systems/c/``: every closed loop all in C, the mixed ones, and the parameter sets beside them."""
    directory.mkdir(parents=True, exist_ok=True)
    fmu_dir = fmu_dir or fmu_dir_for(directory)
    paths = []
    for controller in C_CONTROLLERS:
        path = directory / f"{controller}.ssd"
        write_paper_system(path, controller, fmu_dir, tuple(COMPONENT_FMUS) + ("controller",),
                           f"auv_{controller}_c")  # fmt: skip
        paths.append(path)
        for suffix, in_c in MIXED_C_SYSTEMS.items():
            path = directory / f"{controller}_{suffix}.ssd"
            write_paper_system(path, controller, fmu_dir, in_c, f"auv_{controller}_{suffix}")
            paths.append(path)
    return paths + write_parameter_sets(directory / "parameters")


def write_c3_systems(directory: Path, fmu_dir: str | None = None) -> list[Path]:
    """``systems/c3/``: every closed loop all in C on the FMI 3.0 twins, and the parameter sets beside them."""
    directory.mkdir(parents=True, exist_ok=True)
    fmu_dir = fmu_dir or fmu_dir_for(directory)
    paths = []
    for controller in C_CONTROLLERS:  # the controllers that have a C twin (controllers.toml: c_twin)
        path = directory / f"{controller}.ssd"
        write_paper_system(path, controller, fmu_dir, tuple(COMPONENT_FMUS) + ("controller",),
                           f"auv_{controller}_c3", c_suffix="C3")  # fmt: skip
        paths.append(path)
    return paths + write_parameter_sets(directory / "parameters")


def write_all(systems_dir: Path) -> list[Path]:
    """The three systems and their parameter sets into ``systems_dir``; each names the FMUs by
    :func:`fmu_dir_for`, so it runs from wherever it is written."""
    systems_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for controller in CONTROLLER_FMUS:
        path = systems_dir / f"{controller}.ssd"
        write_paper_system(path, controller, fmu_dir_for(systems_dir))
        paths.append(path)
    paths += write_parameter_sets(systems_dir / "parameters") + write_c_systems(systems_dir / C_SYSTEMS)
    return paths + write_c3_systems(systems_dir / C3_SYSTEMS)
