"""The paper's block diagram as SSP files: ``systems/<controller>.ssd`` and ``systems/parameters/*.ssv``.

The ``.ssd`` files are data that users edit (swap a block by changing a component's ``source``); this
module wrote them once and writes fresh copies on request (``auv-cosim systems``: into ``results/systems``;
``--refresh`` rewrites the committed ones). The controller presets'
``.ssv`` files are generated from ``auv_core/data/controllers.toml``, their one source, and a test checks
that the committed files are current.
"""

from __future__ import annotations

from pathlib import Path

from auv_core.names import AXES, COORDINATES
from orchestrator.algorithms import DEFAULT_ALGORITHM
from orchestrator.ssp import write_ssd, write_ssv

CONTROLLER_FMUS = {"dlismc": "DlismcController.fmu", "pid": "PidController.fmu", "dlpid": "DlpidController.fmu"}
FMU_DIR = "../build/fmus"


def paper_connections() -> list[tuple[str, str, str, str]]:
    """Figure 6 of the paper: reference and plant feed the controller, controller and disturbance the plant."""
    links = [("disturbance", f"tau_d_{a}", "plant", f"tau_d_{a}") for a in AXES]
    links += [("controller", f"tau_{a}", "plant", f"tau_{a}") for a in AXES]
    links += [("plant", n, "controller", n) for n in (*COORDINATES, *AXES)]
    for suffix in ("", "_dot", "_ddot"):
        links += [("reference", f"{c}_d{suffix}", "controller", f"{c}_d{suffix}") for c in COORDINATES]
    return links


def write_paper_system(
    path: Path, controller: str, fmu_dir: str = FMU_DIR, disturbance_fmu: str = "Disturbance.fmu"
) -> None:
    components = {
        "plant": f"{fmu_dir}/AuvPlant.fmu",
        "disturbance": f"{fmu_dir}/{disturbance_fmu}",
        "reference": f"{fmu_dir}/Reference.fmu",
        "controller": f"{fmu_dir}/{CONTROLLER_FMUS[controller]}",
    }
    write_ssd(
        path,
        f"auv_{controller}",
        components,
        paper_connections(),
        parameter_sources={"": ["parameters/scene1.ssv", f"parameters/{controller}_paper.ssv"]},
        stop_time=100.0,
        step_size=0.01,
        algorithm=DEFAULT_ALGORITHM,
    )


def write_parameter_sets(directory: Path) -> list[Path]:
    """Scene selection and every controller preset of controllers.toml as system-level .ssv files."""
    from auv_core.control.presets import available_presets, controller_preset
    from auv_core.reference import available_scenes

    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for scene in available_scenes():
        path = directory / f"scene{scene}.ssv"
        write_ssv(path, f"scene{scene}", {"reference.scene": scene}, f"Scene {scene} of the paper (scenes.toml)")
        paths.append(path)
    for kind in CONTROLLER_FMUS:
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


def fmu_dir_for(folder: Path) -> str:
    """The project's ``build/fmus`` as a system file in ``folder`` names it: relative inside the project
    (``../build/fmus`` from ``systems/``), absolute outside it (``auv-cosim systems --dir /elsewhere``)."""
    import os

    from .project import FMU_BUILD_DIR, PROJECT_ROOT

    where = folder.resolve()
    inside = where == PROJECT_ROOT or PROJECT_ROOT in where.parents
    return Path(os.path.relpath(FMU_BUILD_DIR, where) if inside else FMU_BUILD_DIR).as_posix()


def write_all(systems_dir: Path) -> list[Path]:
    """The three systems and their parameter sets into ``systems_dir``; each names the FMUs by
    :func:`fmu_dir_for`, so it runs from wherever it is written."""
    systems_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for controller in CONTROLLER_FMUS:
        path = systems_dir / f"{controller}.ssd"
        write_paper_system(path, controller, fmu_dir_for(systems_dir))
        paths.append(path)
    return paths + write_parameter_sets(systems_dir / "parameters")
