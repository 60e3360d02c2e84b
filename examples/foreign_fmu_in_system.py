"""Put an FMU from elsewhere into the paper's closed loop, in place of one block, and run it.

The received FMU must have the ports of the block it replaces (names, causalities, types); the engine
checks that when it loads the system, and names any port that does not match, with the closest names.
Here the received FMU is DisturbanceC.fmu, the disturbance hand-written in C (docs/C_FMU.md), in place
of the Python Disturbance.fmu of ``systems/dlismc.ssd``; any FMI 2.0 co-simulation FMU with the same ports
(exported by Modelica, Simulink, 20-sim ...) goes in the same way.

The script writes a new system file (SSP 1.0: the same components, connections and parameters, one
component's source changed), checks it with ``auv-cosim validate``, runs it and the original, and compares
the vehicle's trajectories: two implementations of the same disturbance give the same run.

    python examples/foreign_fmu_in_system.py                                  # the C disturbance, 100 s
    python examples/foreign_fmu_in_system.py --fmu other/Waves.fmu --component disturbance --stop-time 20
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from auv_cosim.cli import main as auv_cosim
from auv_cosim.project import FMU_BUILD_DIR, SYSTEMS_DIR
from orchestrator import read_ssd, simulate, write_ssd


def swapped_system(system: Path, component: str, fmu: Path, out: Path) -> Path:
    """A copy of ``system`` with ``component``'s FMU replaced by ``fmu``, written to ``out``."""
    original = read_ssd(system)
    if component not in original.components:
        raise SystemExit(f"{system} has no component {component!r} (have: {', '.join(original.components)})")
    sources = {name: str(c.source.resolve()) for name, c in original.components.items()}
    sources[component] = str(fmu.resolve())
    connections = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in original.connections]
    values = {name: v.value for name, v in original.parameters.items()}  # the bound parameter sets, inline
    for name, c in original.components.items():
        values.update({f"{name}.{k}": v.value for k, v in c.parameters.items()})
    exp = original.experiment
    out.parent.mkdir(parents=True, exist_ok=True)
    write_ssd(out, f"{original.name}_{fmu.stem}", sources, connections, {"": values}, start_time=exp.start_time,
              stop_time=exp.stop_time, step_size=exp.step_size, algorithm=exp.algorithm)  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu", type=Path, default=FMU_BUILD_DIR / "DisturbanceC.fmu", help="the received FMU")
    parser.add_argument("--component", default="disturbance", help="the block it replaces (default: disturbance)")
    parser.add_argument("--system", type=Path, default=SYSTEMS_DIR / "dlismc.ssd", help="the closed loop")
    parser.add_argument("--stop-time", type=float, default=100.0, help="length of the runs [s] (default: 100)")
    parser.add_argument("--out", type=Path, default=Path("results") / "foreign", help="where the new system goes")
    args = parser.parse_args(argv)

    auv_cosim(["build", "-q"])  # our own FMUs (and the C disturbance), skipped when current
    system = swapped_system(args.system, args.component, args.fmu, args.out / f"{args.system.stem}_{args.fmu.stem}.ssd")
    print(f"wrote {system}")
    if auv_cosim(["validate", str(args.fmu), str(system), "-q"]) != 0:
        auv_cosim(["validate", str(args.fmu), str(system)])  # again, saying what is wrong
        return 1

    ours = simulate(args.system, stop_time=args.stop_time)
    theirs = simulate(system, stop_time=args.stop_time, out_dir=args.out / "run")
    print(f"ran {system.name} to t = {theirs['time'][-1]:g} s; results in {args.out / 'run'}")
    for name in ("plant.x", "plant.y", "plant.z", "plant.psi"):
        gap = np.max(np.abs(theirs[name] - ours[name]))
        print(f"  max |{name} (with {args.fmu.name}) - {name} (original)| = {gap:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
