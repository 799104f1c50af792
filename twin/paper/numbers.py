"""The paper's published numbers, and the tables that put the twin's next to them.

Shared by ``scripts/paper_sim.py`` (Table 4), ``scripts/paper_experiment.py`` (Table 5) and
``python -m twin.reproduce`` (every table and figure of sections V and VI). Errors are stored
in the paper's units (um in Table 4, mm in Table 5), energies in J, forces in N.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence

from twin.paper.markdown import markdown_table
from twin.plant.feed_drive import AXES

UM = 1e6
"""um per m (tables only)."""

# Table 1 of the paper, the motors' electrical data per axis: KE [V s/m], Z [ohm], Pf (the mechanical
# columns are the nominal plant of control/params.toml). The MJCF holds them as custom numerics.
PAPER_TABLE1_MOTORS = {
    "x1": {"KE": 140.00, "Z": 10.00, "Pf": 0.43},
    "x2": {"KE": 200.00, "Z": 15.00, "Pf": 0.45},
}
# Table 4 of the paper: max and mean |e| [um] per axis (x1, x2), total energy [J].
PAPER_TABLE4 = {
    "asmc": {"max": (2.50, 2.68), "mean": (0.77, 1.13), "energy_J": 20.9},
    "smcu": {"max": (1.72, 2.45), "mean": (0.11, 0.13), "energy_J": 21.3},
    "asmcu": {"max": (1.65, 2.44), "mean": (0.11, 0.13), "energy_J": 21.3},
}
# Table 5 [mm, J] and the std(u) of section V.C [N]. ASMCIG's printed means (0.08/0.09 mm) cannot
# be right next to its maxima (0.015/0.024 mm), so they are left out (the reading notes).
PAPER_TABLE5 = {
    "asmc": {"max": (0.033, 0.063), "mean": (0.003, 0.009), "energy_J": 44.3, "std_u_N": 55.00},
    "asmcig": {"max": (0.015, 0.024), "mean": None, "energy_J": 45.9, "std_u_N": 62.97},
    "asmcu": {"max": (0.013, 0.021), "mean": (0.001, 0.007), "energy_J": 44.9, "std_u_N": 55.03},
}
PAPER_FIG17_CHANGE = {"mean": -0.679, "max": -0.355}
"""Section VI, Fig. 17 (200 mm/s, simulation): change of ASMCU's average and maximum tracking error
against ASMC's ("reduced by 67.9 %", "by 35.5 %"); the paper does not say per axis or overall."""

SIM_CONTROLLERS = ("asmc", "asmcig", "smcu", "asmcu", "cascade")
"""Rows of the twin's Table 4 (the paper's three, ASMCIG and the cascade baseline)."""
EXPERIMENT_CONTROLLERS = ("asmc", "asmcig", "asmcu", "cascade")
"""Rows of the twin's Table 5 (the paper's three and the cascade baseline)."""


def _with_paper(value_um: float, paper: float | None) -> str:
    return f"{value_um:.3f}" + (f" ({paper:.2f})" if paper is not None else "")


def table4(reports: dict[str, dict], controllers: Sequence[str] = SIM_CONTROLLERS) -> list[str]:
    """Table 4 rows (one run per controller), the paper's values in parentheses."""
    head = ["controller", "max x1 [µm]", "max x2 [µm]", "mean x1 [µm]", "mean x2 [µm]", "std u x1 [N]",
            "std u x2 [N]", "energy [J]", "eq. (31) energy [J]", "no regen. [J]"]
    rows = []
    for name in controllers:
        axes, paper = reports[name]["axes"], PAPER_TABLE4.get(name)
        cells = [name]
        for key, short in (("max_abs_error_m", "max"), ("mean_abs_error_m", "mean")):
            cells += [_with_paper(axes[a][key] * UM, paper[short][i] if paper else None) for i, a in enumerate(AXES)]
        cells += [f"{axes[a]['input_std_N']:.2f}" for a in AXES]
        r = reports[name]
        cells += [f"{r['energy_electrical_J']:.2f}" + (f" ({paper['energy_J']})" if paper else ""),
                  f"{r['energy_motion_J']:.2f}", f"{r['energy_no_regen_J']:.2f}"]
        rows.append(cells)
    return markdown_table(head, rows)


def ratios(reports: dict[str, dict]) -> list[str]:
    """Table 4's ASMCU/ASMC and SMCU/ASMC error ratios, twin next to paper."""
    head = ["metric", "axis", "ASMCU/ASMC twin", "ASMCU/ASMC paper", "SMCU/ASMC twin", "SMCU/ASMC paper"]
    rows = []
    for key, short in (("mean_abs_error_m", "mean"), ("max_abs_error_m", "max")):
        for i, axis in enumerate(AXES):
            asmc = reports["asmc"]["axes"][axis][key]
            cells = [f"{short} abs e", axis]
            for name in ("asmcu", "smcu"):
                cells += [f"{reports[name]['axes'][axis][key] / asmc:.3f}",
                          f"{PAPER_TABLE4[name][short][i] / PAPER_TABLE4['asmc'][short][i]:.3f}"]
            rows.append(cells)
    return markdown_table(head, rows)


def spread(values: Sequence[float], scale: float = 1.0, digits: int = 3) -> str:
    """``mean [min, max]`` of ``values`` times ``scale``."""
    v = [x * scale for x in values]
    return f"{statistics.fmean(v):.{digits}f} [{min(v):.{digits}f}, {max(v):.{digits}f}]"


def _axis(trials: list[dict], axis: str, key: str) -> list[float]:
    return [t["axes"][axis][key] for t in trials]


def table5(trials: dict[str, list[dict]], controllers: Sequence[str] = EXPERIMENT_CONTROLLERS) -> list[str]:
    """Table 5 rows (mean [min, max] over the trials), the paper's values in parentheses."""
    head = ["controller", "max x1 [µm]", "max x2 [µm]", "mean x1 [µm]", "mean x2 [µm]", "energy [J]",
            "std u x1 [N]", "std u x2 [N]"]
    rows = []
    for name in controllers:
        t, paper = trials[name], PAPER_TABLE5.get(name)

        def cell(key, i, short, t=t, paper=paper):
            value = spread(_axis(t, AXES[i], key), UM)
            if paper and paper[short] is not None:
                value += f" ({paper[short][i] * 1e3:.0f})"
            return value
        rows.append([name, cell("max_abs_error_m", 0, "max"), cell("max_abs_error_m", 1, "max"),
                     cell("mean_abs_error_m", 0, "mean"), cell("mean_abs_error_m", 1, "mean"),
                     spread([x["energy_electrical_J"] for x in t], digits=2)
                     + (f" ({paper['energy_J']})" if paper else ""),
                     spread(_axis(t, "x1", "input_std_N"), digits=2) + (f" ({paper['std_u_N']})" if paper else ""),
                     spread(_axis(t, "x2", "input_std_N"), digits=2)])
    return markdown_table(head, rows)


def mean_over(trials: list[dict], getter: Callable[[dict], float]) -> float:
    """Mean of ``getter(report)`` over the trials."""
    return statistics.fmean(getter(t) for t in trials)


def energy(report: dict) -> float:
    """Electrical energy of both axes [J] (signed, as the paper)."""
    return report["energy_electrical_J"]


def std_u(report: dict) -> float:
    """Standard deviation of the force command [N], mean of the axes."""
    return statistics.fmean(report["axes"][a]["input_std_N"] for a in AXES)


def error(key: str, axis: str | None = None) -> Callable[[dict], float]:
    """Getter of error metric ``key`` [m] on ``axis``, or summed over both axes when None."""
    if axis is None:
        return lambda r: sum(r["axes"][a][key] for a in AXES)
    return lambda r: r["axes"][axis][key]


def table5_ratios(trials: dict[str, list[dict]]) -> list[str]:
    """The paper's experimental claims as ratios of trial means, twin next to paper."""
    rows = []

    def add(label, num, den, getter, paper):
        twin = mean_over(trials[num], getter) / mean_over(trials[den], getter)
        rows.append([label, f"{twin:.3f}", f"{paper:.3f}"])

    p = PAPER_TABLE5
    add("std u, ASMCIG / ASMC", "asmcig", "asmc", std_u, p["asmcig"]["std_u_N"] / p["asmc"]["std_u_N"])
    add("energy, ASMCIG / ASMC", "asmcig", "asmc", energy, p["asmcig"]["energy_J"] / p["asmc"]["energy_J"])
    add("energy, ASMCU / ASMCIG (abstract: -2 %)", "asmcu", "asmcig", energy,
        p["asmcu"]["energy_J"] / p["asmcig"]["energy_J"])
    add("energy, ASMCU / ASMC", "asmcu", "asmc", energy, p["asmcu"]["energy_J"] / p["asmc"]["energy_J"])
    for i, axis in enumerate(AXES):
        add(f"max e {axis}, ASMCU / ASMC", "asmcu", "asmc", error("max_abs_error_m", axis),
            p["asmcu"]["max"][i] / p["asmc"]["max"][i])
        add(f"mean e {axis}, ASMCU / ASMC", "asmcu", "asmc", error("mean_abs_error_m", axis),
            p["asmcu"]["mean"][i] / p["asmc"]["mean"][i])
        add(f"max e {axis}, ASMCIG / ASMC", "asmcig", "asmc", error("max_abs_error_m", axis),
            p["asmcig"]["max"][i] / p["asmc"]["max"][i])
    return markdown_table(["ratio of trial means", "twin", "paper"], rows)
