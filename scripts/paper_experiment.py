"""Table 5 of the paper in the twin: the experiment, five trials per controller.

Reproduces: Table 5 ("Summary of experimental results": maximum and average tracking error per
axis and total energy for ASMC, ASMCIG, ASMCU over five trials), and the control-input standard
deviations of section V.C (ASMC 55.00 N, ASMCIG 62.97 N, ASMCU 55.03 N), in the paper-experiment
scenario: realistic encoder and drive, Table 3 gains, ASMCIG with lambda 2000, five seeds. The
cascade baseline runs beside them.

    python scripts/paper_experiment.py [--seeds 5] [--out docs/paper-experiment.md]

Every number in the output is measured by this run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.paper.numbers import EXPERIMENT_CONTROLLERS, table5, table5_ratios
from twin.plant.feed_drive import AXES
from twin.sim.simulation import RunConfig, run_many

CONTROLLERS = EXPERIMENT_CONTROLLERS


def delay_ablation(reports: dict[str, dict], delayed: dict[str, dict]) -> list[str]:
    head = ["controller", "delay [periods]", "std u x1 [N]", "std u x2 [N]", "energy [J]", "max x1 [um]",
            "max x2 [um]"]
    rows = []
    for name in ("asmc", "asmcig", "asmcu"):
        for steps, r in ((0, reports[name]), (1, delayed[name])):
            rows.append([name, str(steps), *(f"{r['axes'][a]['input_std_N']:.1f}" for a in AXES),
                         f"{r['energy_electrical_J']:.1f}",
                         *(f"{r['axes'][a]['max_abs_error_m'] * 1e6:.3f}" for a in AXES)])
    return markdown_table(head, rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="trials per controller (default: 5, as the paper)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the trajectory's)")
    p.add_argument("--out", type=Path, default=DOCS / "paper-experiment.md")
    args = p.parse_args(argv)
    keys = [(c, s) for c in CONTROLLERS for s in range(args.seeds)]
    delayed_names = ("asmc", "asmcig", "asmcu")
    results = [r.to_json() for r in run_many(
        [RunConfig(controller=c, scenario="paper-experiment", seed=s, duration_s=args.duration) for c, s in keys]
        + [RunConfig(controller=c, scenario="paper-experiment", seed=0, delay_steps=1, duration_s=args.duration)
           for c in delayed_names])]
    reports, delayed = results[:len(keys)], dict(zip(delayed_names, results[len(keys):]))
    trials = {c: [r for (name, _), r in zip(keys, reports) if name == c] for c in CONTROLLERS}
    r0 = reports[0]
    lines = ["# Table 5 in the twin (paper-experiment)", "",
             provenance("python scripts/paper_experiment.py") + f" Scenario paper-experiment: trajectory "
             f"`{r0['trajectory']}` ({r0['simulated_s']:.2f} s), d = {r0['disturbance_N']} N, profile "
             f"`{r0['profile']}` (docs/realism.md), Table 3 gains, seeds 0-{args.seeds - 1}.", "",
             "Each cell: mean [min, max] over the trials; the paper's Table 5 in parentheses (errors converted to "
             "um; ASMCIG's printed means are left out, see the reading notes). Energy: eqs. (27)-(28), (30) with "
             "the current the drive applied, both axes, signed. The paper's std(u) is one number per controller; "
             "it is shown in the x1 column.", "",
             *table5(trials), "", "## The paper's claims as ratios", "", *table5_ratios(trials), "",
             "## One sample of computation delay", "",
             "The same scenario, seed 0, with the command computed from sample k applied at k+1 "
             "(`--delay-steps 1`) instead of as soon as it is computed:", "",
             *delay_ablation({c: trials[c][0] for c in delayed_names}, delayed)]
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
