"""Table 4 of the paper in the twin, and the ablation of the paper's ambiguous readings.

Reproduces: Table 4 ("Summary of simulation results": maximum and average tracking error per
axis for ASMC, SMCU, ASMCU) in the paper-sim scenario (nominal trajectory, d = 30 N, ideal
measurement, Table 2 gains), with ASMCIG and the cascade baseline beside them, and the ratios
ASMCU/ASMC and SMCU/ASMC next to the paper's. Then the ablation of the two readings the notes
mark selectable: the reference model's input (nominal vs literal) and eq. (20)'s switching
factor (3 vs 1).

    python scripts/paper_sim.py [--out docs/paper-sim.md]

Every number in the output is measured by this run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from control import DEFAULT_PARAMS_FILE
from control.registry import sliding_mode
from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.paper.numbers import SIM_CONTROLLERS, UM, ratios, table4
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run, run_many

CONTROLLERS = SIM_CONTROLLERS


READINGS = [("nominal", 3.0), ("nominal", 1.0), ("literal", 3.0), ("literal", 1.0), ("own-error", 3.0)]
EPS_SWEEP = (3.8147e-5, 1.2e-4, 3.8147e-4, 1.2e-3)
"""eps values [m/s] of the sensitivity study: a decade either side of the default."""


def ablation(reports: dict[tuple, dict], asmc: dict) -> list[str]:
    head = ["controller", "reference input", "switching factor", "mean x1 [um]", "mean x2 [um]", "max x1 [um]",
            "max x2 [um]", "mean / ASMC (x1, x2)"]
    rows = []
    for name in ("smcu", "asmcu"):
        for reading in READINGS:
            axes = reports[name, *reading]["axes"]
            rel = ", ".join(f"{axes[a]['mean_abs_error_m'] / asmc['axes'][a]['mean_abs_error_m']:.2f}" for a in AXES)
            rows.append([name, reading[0], f"{reading[1]:g}",
                         *(f"{axes[a]['mean_abs_error_m'] * UM:.3f}" for a in AXES),
                         *(f"{axes[a]['max_abs_error_m'] * UM:.3f}" for a in AXES), rel])
    return markdown_table(head, rows)


def mu_ablation(reports: dict[str, dict], frozen: dict[str, dict]) -> list[str]:
    head = ["controller", "mu", "mean x1 [um]", "mean x2 [um]", "max x1 [um]", "max x2 [um]", "min z x1 [mm]"]
    rows = []
    for name in ("smcu", "asmcu"):
        for label, r in (("eq. (21)", reports[name]), ("frozen at 0", frozen[name])):
            rows.append([name, label, *(f"{r['axes'][a]['mean_abs_error_m'] * UM:.3f}" for a in AXES),
                         *(f"{r['axes'][a]['max_abs_error_m'] * UM:.3f}" for a in AXES), f"{r['z_min_x1_mm']:.2f}"])
    return markdown_table(head, rows)


def eps_sweep(sweep: dict[tuple[str, float], dict]) -> list[str]:
    head = ["eps [m/s]", "ASMC mean x1, x2 [um]", "ASMCU mean x1, x2 [um]", "ASMCU/ASMC mean (x1, x2)",
            "ASMCU/ASMC max (x1, x2)"]
    rows = []
    for eps in EPS_SWEEP:
        a, b = sweep["asmc", eps]["axes"], sweep["asmcu", eps]["axes"]
        rows.append([f"{eps:.3g}", ", ".join(f"{a[x]['mean_abs_error_m'] * UM:.3f}" for x in AXES),
                     ", ".join(f"{b[x]['mean_abs_error_m'] * UM:.3f}" for x in AXES),
                     ", ".join(f"{b[x]['mean_abs_error_m'] / a[x]['mean_abs_error_m']:.2f}" for x in AXES),
                     ", ".join(f"{b[x]['max_abs_error_m'] / a[x]['max_abs_error_m']:.2f}" for x in AXES)])
    return markdown_table(head, rows)


def _compensated_runs(duration: float | None, adapt_mu: bool) -> dict[str, dict]:
    """SMCU and ASMCU, with eq. (21) or with mu held at 0, and the minimum of z on x1 [mm]."""
    out = {}
    for name, adaptive in (("smcu", False), ("asmcu", True)):
        setup = prepare(RunConfig(controller=name, duration_s=duration))
        controller = sliding_mode(name, setup.params, CONTROL_PERIOD_S, {}, setup.preset, adaptive=adaptive,
                                  compensated=True, adapt_mu=adapt_mu)
        mem = MemorySink()
        report = run(setup, [mem], controller).to_json()
        report["z_min_x1_mm"] = float(mem["x1/ctrl/z_m"].min() * 1e3)
        out[name] = report
    return out


def _eps_params(directory: Path, eps: float) -> Path:
    """A copy of the shipped parameter file with eps changed, as a user would make it."""
    text = DEFAULT_PARAMS_FILE.read_text()
    old = "eps = 3.8147e-4"
    if old not in text:
        raise SystemExit(f"{DEFAULT_PARAMS_FILE}: no line '{old}' to vary")
    path = directory / f"params-eps-{eps:.3g}.toml"
    path.write_text(text.replace(old, f"eps = {eps!r}", 1))
    return path


def findings(reports: dict[str, dict], ablated: dict[tuple, dict], frozen: dict[str, dict]) -> list[str]:
    """Sentences stating what the tables show, with the measured figures."""
    def mean(report, axis):
        return report["axes"][axis]["mean_abs_error_m"]

    out = []
    for axis in AXES:
        lit = mean(ablated["asmcu", "literal", 3.0], axis) / mean(ablated["asmcu", "nominal", 3.0], axis)
        one = mean(ablated["asmcu", "nominal", 1.0], axis) / mean(ablated["asmcu", "nominal", 3.0], axis)
        out.append(f"- {axis}: the literal reading multiplies ASMCU's mean error by {lit:.1f}; the proof's "
                   f"switching factor 1 instead of 3 changes it by a factor {one:.2f}.")
    when = "; ".join(f"{n} " + ", ".join(f"{reports[n]['axes'][a]['max_abs_error_time_s']:.3f}" for a in AXES)
                     for n in CONTROLLERS)
    out.append(f"- Time of the maximum error [s] (x1, x2): {when}. x1 starts moving at 0 s and x2 at 0.2 s.")
    e = {n: reports[n]["energy_electrical_J"] for n in ("asmc", "smcu", "asmcu")}
    out.append(f"- Energy: ASMCU / ASMC = {e['asmcu'] / e['asmc']:.4f}, SMCU / ASMC = {e['smcu'] / e['asmc']:.4f} "
               f"(paper {21.3 / 20.9:.4f} for both); the motion alone needs {reports['asmc']['energy_motion_J']:.2f} J "
               f"(eq. 31) against the paper's 20.9 J, the reconstructed trajectory being longer at speed.")
    for axis in AXES:
        ratio = "/".join(f"{mean(frozen[n], axis) / mean(reports[n], axis):.2f}" for n in ("smcu", "asmcu"))
        out.append(f"- {axis}: with mu frozen at 0 the mean error of SMCU/ASMCU is {ratio} of theirs with "
                   f"eq. (21): the switching term costs accuracy here; it is what brings z back (min z on x1 "
                   f"{frozen['asmcu']['z_min_x1_mm']:.1f} mm frozen, {reports['asmcu']['z_min_x1_mm']:.1f} mm "
                   "with it).")
    best_comp = min(("smcu", "asmcu"), key=lambda n: sum(mean(reports[n], a) for a in AXES))
    out.append(f"- With the default readings, the lower mean error of the two compensated controllers is "
               f"{best_comp.upper()}'s (the paper has ASMCU slightly ahead).")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DOCS / "paper-sim.md")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the trajectory's)")
    args = p.parse_args(argv)

    main_configs = [RunConfig(controller=c, duration_s=args.duration) for c in CONTROLLERS]
    ablation_keys = [(c, r, f) for c in ("smcu", "asmcu") for r, f in READINGS]
    ablation_configs = [RunConfig(controller=c, reference_input=r, switching_factor=f, duration_s=args.duration)
                        for c, r, f in ablation_keys]
    with tempfile.TemporaryDirectory() as tmp:
        sweep_keys = [(c, eps) for eps in EPS_SWEEP for c in ("asmc", "asmcu")]
        sweep_configs = [RunConfig(controller=c, params=_eps_params(Path(tmp), eps), duration_s=args.duration)
                         for c, eps in sweep_keys]
        results = [r.to_json() for r in run_many(main_configs + ablation_configs + sweep_configs)]
    reports = dict(zip(CONTROLLERS, results[:len(CONTROLLERS)]))
    ablated = dict(zip(ablation_keys, results[len(CONTROLLERS):len(CONTROLLERS) + len(ablation_keys)]))
    sweep = dict(zip(sweep_keys, results[len(CONTROLLERS) + len(ablation_keys):]))
    frozen = _compensated_runs(args.duration, adapt_mu=False)
    for name, report in _compensated_runs(args.duration, adapt_mu=True).items():
        reports[name]["z_min_x1_mm"] = report["z_min_x1_mm"]

    r0 = reports["asmcu"]
    lines = ["# Table 4 in the twin (paper-sim)", "",
             provenance("python scripts/paper_sim.py") + " Scenario paper-sim: trajectory "
             f"`{r0['trajectory']}` ({r0['simulated_s']:.2f} s), d = {r0['disturbance_N']} N, ideal measurement, "
             "Table 2 gains, the open constants and default readings of `control/params.toml`. "
             "Twin values, the paper's Table 4 in parentheses; the absolute numbers depend on the reconstructed "
             "trajectory (see docs/model.md), the ratios are the claims to compare. Energy: both axes, eqs. "
             "(27)-(28), (30) with the current the drive applied (signed, as the paper); eq. (31): what the motion "
             "itself needs; no regen.: the electrical energy with braking power discarded.", "",
             *table4(reports), "", "## Ratios to ASMC", "", *ratios(reports), "",
             "## Ablation of the readings", "",
             "The reference model's input (`--reference-input`) and eq. (20)'s switching factor "
             "(`--switching-factor`) only matter with the compensator (SMCU, ASMCU).", "",
             *ablation(ablated, reports["asmc"]), "",
             "## The switching term of the compensator (eq. 21 disconnected)", "",
             "SMCU and ASMCU with mu held at 0, so that eq. (20) is `v = -alpha*z_dot` alone:", "",
             *mu_ablation(reports, frozen), "",
             "## Sensitivity to eps (eq. 13)", "",
             "ASMC and ASMCU with eps a decade either side of the default (a copy of the parameter file each):", "",
             *eps_sweep(sweep), "", "What the tables show:", "", *findings(reports, ablated, frozen)]
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
