"""Measure what docs/model.md claims about the plant, the trajectories and the baseline.

Reproduces: Table 1 of the paper (by least-squares identification of the simulated plant, not by
reading the XML), and checks the numerics the model's comments promise (coupling slip at
200 mm/s, stiction below breakaway). Also reports the reconstructed trajectories (peak speed,
peak acceleration, eq. (31) energy next to Table 4's 20.9 J) and the cascade baseline's errors.

    python scripts/model_report.py [--model FILE] [--out docs/model-report.md]

Writes a Markdown report; every number in it is measured by this run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from twin.identify import default_excitation, fit_eq3, open_loop
from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.plant.feed_drive import AXES, DEFAULT_MODEL, FeedDrive
from twin.reference.trajectory import NAMED
from twin.sim.energy import motion_energy_J
from twin.sim.params import load_params
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run

PAPER_TABLE4_ENERGY_J = 20.9
"""Table 4, ASMC: total energy of the paper's (unavailable) simulation trajectory [J]."""


def identification(model: Path) -> list[str]:
    nominal = load_params().plant
    plant = FeedDrive(model)
    fitted = fit_eq3(open_loop(plant, default_excitation, 4.0, [nominal[a].Kmu for a in AXES]))
    rows = []
    for axis in AXES:
        for key, unit in (("Je", "N s^2/m"), ("Be", "N s/m"), ("L", "N")):
            got, want = fitted[axis][key], getattr(nominal[axis], key)
            rows.append([axis, f"{key} [{unit}]", f"{got:.3f}", f"{want:.2f}", f"{(got - want) / want * 100:+.3f} %"])
    used = ", ".join(f"{axis} {fitted[axis]['used'] * 100:.1f} %" for axis in AXES)
    return ["## Table 1 by identification", "",
            "Open loop, 4 s of two sines per axis (force through the nominal Kmu, no disturbance),",
            f"least squares of `u = Je*xdd + Be*xd + L*sign(xd)` on the samples moving faster than 2 mm/s ({used}).",
            "", *markdown_table(["axis", "parameter", "identified", "Table 1", "difference"], rows), ""]


def stiction(model: Path) -> list[str]:
    nominal = load_params().plant
    rows = []
    for fraction in (0.5, 0.98, 1.02):
        plant = FeedDrive(model)
        coulomb = [p.L for p in plant.params]
        r = open_loop(plant, lambda t, c=coulomb, f=fraction: [f * x for x in c], 1.0,
                      [nominal[a].Kmu for a in AXES])
        rows.append([f"{fraction:.2f} L"] + [f"{abs(r.pos_m[-1, i]) * 1e6:.4g} um" for i in range(len(AXES))])
    return ["## Coulomb friction: sticking below breakaway", "",
            "Displacement after 1 s of a constant force, from rest:", "",
            *markdown_table(["force", *AXES], rows), ""]


def closed_loop(model: Path) -> list[str]:
    rows, slip_rows = [], []
    for name in NAMED:
        mem = MemorySink()
        outcome = run(prepare(RunConfig(controller="cascade", model=model, trajectory=name)), [mem])
        report = outcome.to_json()
        for axis, m in report["axes"].items():
            rows.append([name, axis, f"{m['max_abs_error_m'] * 1e6:.3f}", f"{m['mean_abs_error_m'] * 1e6:.4f}",
                         f"{m['rms_error_m'] * 1e6:.4f}", f"{m['input_std_N']:.2f}", f"{m['max_abs_current_A']:.3f}"])
            slip = np.abs(mem[f"{axis}/table/pos_m"] - mem[f"{axis}/meas/pos_m"]).max()
            peak = np.abs(mem[f"{axis}/table/vel_m_s"]).max()
            slip_rows.append([name, axis, f"{peak * 1e3:.1f}", f"{slip * 1e12:.1f} pm"])
        if not outcome.ok:
            raise SystemExit(f"{name}: run {outcome.status}: {outcome.message}")
    return ["## Screw coupling slip", "", "Largest |x - p/(2 pi) theta| over a closed-loop run (cascade):", "",
            *markdown_table(["trajectory", "axis", "peak speed [mm/s]", "max slip"], slip_rows), "",
            "## Cascade baseline (d = 30 N, ideal measurement)", "",
            *markdown_table(["trajectory", "axis", "max abs e [um]", "mean abs e [um]", "RMS e [um]", "std u [N]",
                     "max abs i [A]"], rows), ""]


def trajectories(model: Path) -> list[str]:
    plant = FeedDrive(model).params
    rows = []
    for name, make in NAMED.items():
        tr = make()
        t = np.arange(0.0, tr.duration_s, 1e-4)
        pos, vel, acc = tr.sample(t)
        energy = [motion_energy_J(plant[i], t, vel[i], acc[i]) for i in range(len(AXES))]
        for i, axis in enumerate(AXES):
            rows.append([name, axis, f"{tr.duration_s:.2f}", f"{pos[i].min() * 1e3:.1f} .. {pos[i].max() * 1e3:.1f}",
                         f"{np.abs(vel[i]).max() * 1e3:.1f}", f"{np.abs(acc[i]).max():.3f}", f"{energy[i]:.2f}"])
        rows.append([name, "total", "", "", "", "", f"**{sum(energy):.2f}**"])
    return ["## Reconstructed trajectories", "",
            f"Eq. (31) energy of each reference motion (the model's constants, Table 1), next to the "
            f"{PAPER_TABLE4_ENERGY_J} J",
            "of the paper's Table 4 (ASMC), as a plausibility check of the reconstruction:", "",
            *markdown_table(["trajectory", "axis", "duration [s]", "range [mm]", "peak v [mm/s]", "peak a [m/s^2]",
                     "eq. (31) energy [J]"], rows), ""]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL)
    p.add_argument("--out", type=Path, default=DOCS / "model-report.md")
    args = p.parse_args(argv)
    write_report(args.out, ["# Model report", "", provenance("python scripts/model_report.py")
                            + f" Model `{args.model.name}`.", "",
                            *identification(args.model), *stiction(args.model), *closed_loop(args.model),
                            *trajectories(args.model)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
