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
import statistics
import sys
from pathlib import Path

from twin.report import DOCS, markdown_table, provenance, write_report
from twin.simulation import RunConfig, run_many

# Table 5 [mm, J] and the std(u) of section V.C [N]. ASMCIG's printed means (0.08/0.09 mm) cannot
# be right next to its maxima (0.015/0.024 mm), so they are left out (the reading notes).
PAPER_TABLE5 = {
    "asmc": {"max": (0.033, 0.063), "mean": (0.003, 0.009), "energy_J": 44.3, "std_u_N": 55.00},
    "asmcig": {"max": (0.015, 0.024), "mean": None, "energy_J": 45.9, "std_u_N": 62.97},
    "asmcu": {"max": (0.013, 0.021), "mean": (0.001, 0.007), "energy_J": 44.9, "std_u_N": 55.03},
}
CONTROLLERS = ("asmc", "asmcig", "asmcu", "cascade")
AXES = ("x1", "x2")


def _spread(values: list[float], scale: float = 1.0, digits: int = 3) -> str:
    v = [x * scale for x in values]
    return f"{statistics.fmean(v):.{digits}f} [{min(v):.{digits}f}, {max(v):.{digits}f}]"


def _axis(trials: list[dict], axis: str, key: str) -> list[float]:
    return [t["axes"][axis][key] for t in trials]


def table5(trials: dict[str, list[dict]]) -> list[str]:
    head = ["controller", "max x1 [um]", "max x2 [um]", "mean x1 [um]", "mean x2 [um]", "energy [J]",
            "std u x1 [N]", "std u x2 [N]"]
    rows = []
    for name in CONTROLLERS:
        t, paper = trials[name], PAPER_TABLE5.get(name)

        def cell(key, i, short, t=t, paper=paper):
            value = _spread(_axis(t, AXES[i], key), 1e6)
            if paper and paper[short] is not None:
                value += f" ({paper[short][i] * 1e3:.0f})"
            return value
        rows.append([name, cell("max_abs_error_m", 0, "max"), cell("max_abs_error_m", 1, "max"),
                     cell("mean_abs_error_m", 0, "mean"), cell("mean_abs_error_m", 1, "mean"),
                     _spread([x["energy_electrical_J"] for x in t], digits=2)
                     + (f" ({paper['energy_J']})" if paper else ""),
                     _spread(_axis(t, "x1", "input_std_N"), digits=2) + (f" ({paper['std_u_N']})" if paper else ""),
                     _spread(_axis(t, "x2", "input_std_N"), digits=2)])
    return markdown_table(head, rows)


def _mean_over(trials: list[dict], getter) -> float:
    return statistics.fmean(getter(t) for t in trials)


def claims(trials: dict[str, list[dict]]) -> list[str]:
    """The paper's experimental claims as ratios of trial means, twin next to paper."""
    def energy(t):
        return t["energy_electrical_J"]

    def std_u(t):
        return statistics.fmean(t["axes"][a]["input_std_N"] for a in AXES)

    def err(key, axis):
        return lambda t: t["axes"][axis][key]

    rows = []

    def add(label, num, den, getter, paper):
        twin = _mean_over(trials[num], getter) / _mean_over(trials[den], getter)
        rows.append([label, f"{twin:.3f}", f"{paper:.3f}"])

    p = PAPER_TABLE5
    add("std u, ASMCIG / ASMC", "asmcig", "asmc", std_u, p["asmcig"]["std_u_N"] / p["asmc"]["std_u_N"])
    add("energy, ASMCIG / ASMC", "asmcig", "asmc", energy, p["asmcig"]["energy_J"] / p["asmc"]["energy_J"])
    add("energy, ASMCU / ASMCIG (abstract: -2 %)", "asmcu", "asmcig", energy,
        p["asmcu"]["energy_J"] / p["asmcig"]["energy_J"])
    add("energy, ASMCU / ASMC", "asmcu", "asmc", energy, p["asmcu"]["energy_J"] / p["asmc"]["energy_J"])
    for i, axis in enumerate(AXES):
        add(f"max e {axis}, ASMCU / ASMC", "asmcu", "asmc", err("max_abs_error_m", axis),
            p["asmcu"]["max"][i] / p["asmc"]["max"][i])
        add(f"mean e {axis}, ASMCU / ASMC", "asmcu", "asmc", err("mean_abs_error_m", axis),
            p["asmcu"]["mean"][i] / p["asmc"]["mean"][i])
        add(f"max e {axis}, ASMCIG / ASMC", "asmcig", "asmc", err("max_abs_error_m", axis),
            p["asmcig"]["max"][i] / p["asmc"]["max"][i])
    return markdown_table(["ratio of trial means", "twin", "paper"], rows)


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
    results = run_many([RunConfig(controller=c, scenario="paper-experiment", seed=s, duration_s=args.duration)
                        for c, s in keys]
                       + [RunConfig(controller=c, scenario="paper-experiment", seed=0, delay_steps=1,
                                    duration_s=args.duration) for c in delayed_names])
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
             *table5(trials), "", "## The paper's claims as ratios", "", *claims(trials), "",
             "## One sample of computation delay", "",
             "The same scenario, seed 0, with the command computed from sample k applied at k+1 "
             "(`--delay-steps 1`) instead of as soon as it is computed:", "",
             *delay_ablation({c: trials[c][0] for c in delayed_names}, delayed)]
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
