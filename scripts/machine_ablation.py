"""Which element of the machine model changes what the paper's controllers do: docs/machine-ablation.md.

Beyond the paper (its plant is eq. 3). Starting from models/feed_drive_xy_machine.xml, each variant takes
one element away (MjSpec edits, written to a temporary MJCF): the screws' axial compliance (a rigid tendon
equality instead), the current loop (a plain motor), LuGre (Coulomb frictionloss at the same level on the
guideways), cogging and the nut torque. Every variant runs the paper's controllers in paper-sim and
paper-experiment (seed 0), and a period of computation delay on top (``--delay-steps 1``).

    python scripts/machine_ablation.py [--duration 2.6] [--out docs/machine-ablation.md]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import mujoco

from control import PAPER_CONTROLLERS
from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.paper.numbers import UM
from twin.plant.feed_drive import AXES, passive_elements
from twin.plant.model_files import MACHINE_MODEL
from twin.sim.simulation import RunConfig, prepare, run


def _rigid(spec: mujoco.MjSpec) -> None:
    for i in (1, 2):
        tendon = spec.tendon(f"screw{i}")
        tendon.stiffness, tendon.damping = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        spec.add_equality(name=f"screw{i}", type=mujoco.mjtEq.mjEQ_TENDON, name1=f"screw{i}",
                          objtype=mujoco.mjtObj.mjOBJ_TENDON, solref=[2e-4, 1.0],
                          solimp=[0.9999, 0.9999, 0.001, 0.5, 2.0])


def _no_current_loop(spec: mujoco.MjSpec) -> None:
    for i in (1, 2):
        spec.actuator(f"motor{i}").dyntype = mujoco.mjtDyn.mjDYN_NONE


def _coulomb_guideways(spec: mujoco.MjSpec) -> None:
    model = spec.compile()
    for element in passive_elements(model):
        if element.lugre:
            spec.joint(element.joint).frictionloss = element.lugre[2]
            spec.delete(spec.actuator(element.name))


def _no_cogging(spec: mujoco.MjSpec) -> None:
    for element in passive_elements(spec.compile()):
        if element.cogging:
            spec.delete(spec.actuator(element.name))


VARIANTS = {
    "machine model": None,
    "rigid screws": _rigid,
    "no current-loop filter (experiment: the drive's 2 kHz loop)": _no_current_loop,
    "Coulomb guideways (no LuGre)": _coulomb_guideways,
    "no cogging, no nut torque": _no_cogging,
}
"""Variant name -> the MjSpec edit that takes one element away (None: the shipped machine model)."""


def variant_file(edit, directory: Path, name: str) -> Path:
    if edit is None:
        return MACHINE_MODEL
    spec = mujoco.MjSpec.from_file(str(MACHINE_MODEL))
    edit(spec)
    path = directory / f"{name}.xml"
    path.write_text(spec.to_xml())
    return path


def row(name: str, scenario: str, delay: int, controller: str, report: dict) -> list[str]:
    axes = report["axes"]
    return [name, scenario + (" + delay" if delay else ""), controller, report["status"],
            *(f"{axes[a]['max_abs_error_m'] * UM:.3f}" for a in AXES),
            *(f"{axes[a]['table_max_abs_error_m'] * UM:.3f}" for a in AXES),
            *(f"{axes[a]['mean_abs_error_m'] * UM:.3f}" for a in AXES),
            *(f"{axes[a]['input_std_N']:.0f}" for a in AXES), f"{report['energy_electrical_J']:.1f}"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the trajectory's)")
    p.add_argument("--out", type=Path, default=DOCS / "machine-ablation.md")
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, edit in VARIANTS.items():
            model = variant_file(edit, Path(tmp), f"variant{len(rows)}")
            for scenario in ("paper-sim", "paper-experiment"):
                for delay in (0, 1):
                    for controller in PAPER_CONTROLLERS:
                        config = RunConfig(controller=controller, scenario=scenario, model=model,
                                           duration_s=args.duration, delay_steps=delay)
                        report = run(prepare(config)).to_json()
                        rows.append(row(name, scenario, delay, controller, report))
    head = ["model", "scenario", "controller", "status", "max x1", "max x2", "true max x1", "true max x2",
            "mean x1", "mean x2", "std u x1 [N]", "std u x2 [N]", "energy [J]"]
    lines = [
        "# The machine model, one element at a time", "",
        provenance(" ".join(["python scripts/machine_ablation.py", *(sys.argv[1:] if argv is None else argv)])), "",
        __doc__.split("\n\n")[1].replace("\n", " "), "",
        "Errors in um: max / mean |e| of the encoder (what the controller measures) and the true table's max |e| "
        "(after the screw's deflection). \"+ delay\": one control period of computation delay (`--delay-steps 1`). "
        "The variants are written with `MjSpec.to_xml` (6 significant digits), so their lumped values differ from "
        "Table 1 by up to 1e-6 relative.", "",
        *markdown_table(head, rows), "",
    ]
    write_report(args.out, lines)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
