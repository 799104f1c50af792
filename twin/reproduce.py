"""Reproduce sections V and VI of the paper from one command: ``python -m twin.reproduce``.

Reproduces: Table 4 (simulation) and Table 5 (experiment, five trials) next to the paper's numbers,
Figs. 3-4 (reference positions, velocities), 6-7 (simulated tracking errors, control inputs),
8-10 (experimental tracking errors, maximum error per trial, control inputs), 11 (uncertainty
states), 12 (adaptive gains), 13 (energy per trial), 14-15 (errors and inputs under similar
tracking performance), 16 (Je and Be of the plant changed by +-10 %), 17 (200 mm/s), a contouring
test the paper names as future work (a circle interpolated by both axes), and a row for every claim
of the abstract and conclusion saying whether the twin reproduces it. Writes ``docs/results.md``
and ``docs/figures/*.png``; every number and curve in them is measured by the run.

    python -m twin.reproduce [--duration S] [--seeds N] [--processes N] [--out DIR]

All runs are independent and go to a pool of processes (one per core), with a progress bar.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from tqdm import tqdm

from control import DEFAULT_PARAMS_FILE
from twin.cli import Parser, guarded, integer, positive
from twin.errors import SimulationError, TwinError
from twin.paper import figures
from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.paper.numbers import (
    EXPERIMENT_CONTROLLERS,
    PAPER_FIG17_CHANGE,
    PAPER_TABLE4,
    PAPER_TABLE5,
    SIM_CONTROLLERS,
    UM,
    energy,
    error,
    mean_over,
    ratios,
    spread,
    std_u,
    table4,
    table5,
    table5_ratios,
)
from twin.plant.feed_drive import AXES, DEFAULT_MODEL
from twin.plant.model_files import MACHINE_MODEL, VARIANTS, variant_path
from twin.reference.contour import path_distance_m, radial_error_m
from twin.reference.trajectory import CIRCLE_CENTRE_M, CIRCLE_FEED_M_S, CIRCLE_RADIUS_M, CIRCLE_RAMP_S, get_trajectory
from twin.sim.parallel import map_processes
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, compile_ahead, prepare, run

CALIBRATED = {scenario: DEFAULT_PARAMS_FILE.parent / "calibrated" / f"table{n}_asmc.toml"
              for scenario, n in (("paper-sim", 4), ("paper-experiment", 5))}
"""The parameter files python -m twin.calibrate fitted on ASMC's rows of Tables 4 and 5 (shipped)."""

SERIES_STEP = 5
"""Keep every 5th control period (1 kHz) of the series drawn in the figures."""
SERIES_COLUMNS = ("ref/pos_m", "ref/vel_m_s", "error_m", "force_cmd_N", "ctrl/z_m", "ctrl/mu_m_s2", "ctrl/k_hat_1_s")
"""Per-axis columns kept for the figures."""
PATH_SPACING_M = 1e-6
"""Spacing of the reference path's samples for the contour error [m] (chord error < 0.01 nm on 25 mm)."""
FIG16_CONTROLLERS = ("asmc", "smcu", "asmcu")
FIG17_CONTROLLERS = ("asmc", "smcu", "asmcu")
CIRCLE_SCENARIOS = ("paper-sim", "paper-experiment")
PAPER_CLAIMS = {
    "mean": ("abstract, conclusion", "the average tracking error could be reduced by 33.33 %", -0.3333),
    "max": ("abstract, conclusion", "the maximum tracking error by about 64 % on average", -0.64),
    "energy": ("abstract, conclusion", "the energy consumption could be reduced by 2 % on average under similar "
               "tracking performance", -0.02),
}
"""The abstract's and conclusion's claims: where, their wording, the stated relative change."""


@dataclass(frozen=True)
class Job:
    """One run of the reproduction: its key in the results, its configuration, and whether to keep its series."""

    key: tuple
    config: RunConfig
    keep_series: bool = False


def circle_metrics(sink: MemorySink, trajectory_name: str = "circle") -> tuple[dict, dict[str, np.ndarray]]:
    """Contouring errors of a circle run from the true table positions, over the revolution at constant feed.

    Returns the metrics [m] (max |radial error|, circular deviation = max - min radius, mean and max
    distance to the reference path, max of the vector tracking error, which also counts the lag
    along the path) and the decimated angle [rad] and radial error [m] series for the figure.
    """
    t = sink["time_s"]
    points = np.c_[sink["x1/table/pos_m"], sink["x2/table/pos_m"]]
    full_turn_s = 2 * math.pi * CIRCLE_RADIUS_M / CIRCLE_FEED_M_S
    window = (t >= CIRCLE_RAMP_S) & (t <= CIRCLE_RAMP_S + full_turn_s)
    if not window.any():            # a shortened run ends inside the ramp: take what it has
        window = np.ones_like(t, dtype=bool)
    trajectory = get_trajectory(trajectory_name)
    path_t = np.linspace(0.0, trajectory.duration_s, math.ceil(trajectory.duration_s * CIRCLE_FEED_M_S
                                                               / PATH_SPACING_M) + 1)
    path = np.array(trajectory.sample(path_t)[0]).T
    radial = radial_error_m(points[window], CIRCLE_CENTRE_M, CIRCLE_RADIUS_M)
    contour = path_distance_m(path, points[window])
    tracking = np.hypot(sink["x1/table_error_m"], sink["x2/table_error_m"])[window]
    angle = np.arctan2(points[window, 1] - CIRCLE_CENTRE_M[1], points[window, 0] - CIRCLE_CENTRE_M[0])
    metrics = {"max_abs_radial_error_m": float(np.abs(radial).max()),
               "circular_deviation_m": float(radial.max() - radial.min()),
               "mean_contour_error_m": float(contour.mean()), "max_contour_error_m": float(contour.max()),
               "max_tracking_error_m": float(tracking.max()), "evaluated_s": float(window.sum() * (t[1] - t[0]))}
    series = {"contour/angle_rad": angle[::SERIES_STEP], "contour/radial_error_m": radial[::SERIES_STEP]}
    return metrics, series


def run_job(job: Job) -> tuple[dict, dict[str, np.ndarray]]:
    """Run ``job`` (in a worker process): its metrics JSON and its decimated series."""
    sink = MemorySink()
    outcome = run(prepare(job.config), [sink])
    if not outcome.ok:
        raise SimulationError(f"{' '.join(map(str, job.key))}: {outcome.message}")
    report = outcome.to_json()          # the paper's tables read the metrics JSON, as a user's would
    series: dict[str, np.ndarray] = {}
    if job.config.trajectory == "circle":
        report["contour"], series = circle_metrics(sink)
    if job.keep_series:
        names = ["time_s", *(f"{a}/{c}" for a in AXES for c in SERIES_COLUMNS)]
        series |= {n: sink[n][::SERIES_STEP] for n in names if n in sink.index}
    return report, series


def run_jobs(jobs: Sequence[Job], processes: int, progress: bool = True) -> dict[tuple, tuple[dict, dict]]:
    """Run every job, on ``processes`` worker processes (1: in this process); results by key."""
    if processes > 1:
        compile_ahead([job.config for job in jobs])
    with tqdm(total=len(jobs), desc="runs", unit="run", disable=not progress, file=sys.stderr) as bar:
        results = map_processes(run_job, jobs, processes, bar.update)
    return {job.key: result for job, result in zip(jobs, results)}


def build_jobs(duration_s: float | None, seeds: int) -> list[Job]:
    """Every run of the reproduction."""
    d = duration_s
    jobs = [Job(("table4", c), RunConfig(controller=c, duration_s=d), keep_series=True) for c in SIM_CONTROLLERS]
    jobs += [Job(("table5", c, s), RunConfig(controller=c, scenario="paper-experiment", seed=s, duration_s=d),
                 keep_series=s == 0) for c in EXPERIMENT_CONTROLLERS for s in range(seeds)]
    jobs += [Job(("fig16", v, c), RunConfig(controller=c, model=variant_path(v), duration_s=d), keep_series=True)
             for v in VARIANTS for c in FIG16_CONTROLLERS]
    jobs += [Job(("fig17", c), RunConfig(controller=c, trajectory="high-speed", duration_s=d), keep_series=True)
             for c in FIG17_CONTROLLERS]
    jobs += [Job(("circle", sc, c), RunConfig(controller=c, scenario=sc, trajectory="circle", duration_s=d),
                 keep_series=c == "asmcu" and sc == "paper-sim") for sc in CIRCLE_SCENARIOS for c in SIM_CONTROLLERS]
    if all(path.is_file() for path in CALIBRATED.values()):
        sim, exp = CALIBRATED["paper-sim"], CALIBRATED["paper-experiment"]
        jobs += [Job(("cal-table4", c), RunConfig(controller=c, params=sim, duration_s=d)) for c in SIM_CONTROLLERS]
        jobs += [Job(("cal-table5", c, s), RunConfig(controller=c, scenario="paper-experiment", seed=s, params=exp,
                                                   duration_s=d)) for c in EXPERIMENT_CONTROLLERS for s in range(seeds)]
        jobs += [Job(("cal-fig17", c), RunConfig(controller=c, trajectory="high-speed", params=sim, duration_s=d))
                 for c in FIG17_CONTROLLERS]
    jobs += [Job(("machine4", c), RunConfig(controller=c, model=MACHINE_MODEL, duration_s=d)) for c in SIM_CONTROLLERS]
    jobs += [Job(("machine5", c, s), RunConfig(controller=c, model=MACHINE_MODEL, scenario="paper-experiment", seed=s,
                                                duration_s=d)) for c in EXPERIMENT_CONTROLLERS for s in range(seeds)]
    return jobs


# -- the report --------------------------------------------------------------------------------

def _pct(x: float) -> str:
    return f"{x * 100:+.1f} %"


def change(num: Sequence[dict], den: Sequence[dict], getter: Callable[[dict], float]) -> float:
    """Relative change of the trial mean of ``getter`` from ``den`` to ``num`` (-0.33: 33 % lower)."""
    return mean_over(list(num), getter) / mean_over(list(den), getter) - 1.0


def verdict(paper: float, twin: float) -> str:
    """Whether the twin's relative change reproduces the paper's: the same direction and a size within a
    factor of two of the paper's; the same direction otherwise is "partly"."""
    if paper * twin <= 0.0:
        return "**no** (opposite direction)" if twin * paper < 0.0 else "**no** (no change)"
    if abs(twin) < 0.5 * abs(paper):
        return "partly (same direction, less than half the size)"
    if abs(twin) > 2.0 * abs(paper):
        return "partly (same direction, more than twice the size)"
    return "yes"


def _paper_sum(table: dict, name: str, short: str) -> float:
    return sum(table[name][short])


class Results:
    """The runs of a reproduction, grouped as the report uses them."""

    def __init__(self, out: dict[tuple, tuple[dict, dict]], seeds: int):
        self.sim = {c: out["table4", c][0] for c in SIM_CONTROLLERS}
        self.sim_series = {c: out["table4", c][1] for c in SIM_CONTROLLERS}
        self.trials = {c: [out["table5", c, s][0] for s in range(seeds)] for c in EXPERIMENT_CONTROLLERS}
        self.exp_series = {c: out["table5", c, 0][1] for c in EXPERIMENT_CONTROLLERS}
        self.variants = {(v, c): out["fig16", v, c] for v in VARIANTS for c in FIG16_CONTROLLERS}
        self.fast = {c: out["fig17", c] for c in FIG17_CONTROLLERS}
        self.circle = {(sc, c): out["circle", sc, c] for sc in CIRCLE_SCENARIOS for c in SIM_CONTROLLERS}
        self.calibrated = (SimpleNamespace(
            sim={c: out["cal-table4", c][0] for c in SIM_CONTROLLERS},
            trials={c: [out["cal-table5", c, s][0] for s in range(seeds)] for c in EXPERIMENT_CONTROLLERS},
            fast={c: out["cal-fig17", c] for c in FIG17_CONTROLLERS}) if ("cal-table4", "asmc") in out else None)
        """Tables 4, 5 and Fig. 17 with the constants calibrated on ASMC (twin.calibrate), or None."""
        self.machine_sim = {c: out["machine4", c][0] for c in SIM_CONTROLLERS}
        self.machine_trials = {c: [out["machine5", c, s][0] for s in range(seeds)] for c in EXPERIMENT_CONTROLLERS}


def claims_table(r: Results) -> list[str]:
    """Every claim of the abstract and conclusion (and the comparisons of sections V-VI), twin next to paper."""
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    t, p5, p4 = r.trials, PAPER_TABLE5, PAPER_TABLE4
    rows = []

    def add(where, wording, what, stated, from_table, twin):
        rows.append([where, wording, what, _pct(stated) if stated is not None else "-",
                     _pct(from_table) if from_table is not None else "-", _pct(twin),
                     verdict(stated if stated is not None else from_table, twin)])

    for key, getter, what in (("mean", mean_sum, "mean abs e, sum of both axes, ASMCU vs ASMC, experiment"),
                              ("max", max_sum, "max abs e, sum of both axes, ASMCU vs ASMC, experiment")):
        where, wording, stated = PAPER_CLAIMS[key]
        add(where, f'"{wording}"', what, stated,
            _paper_sum(p5, "asmcu", key) / _paper_sum(p5, "asmc", key) - 1, change(t["asmcu"], t["asmc"], getter))
    where, wording, stated = PAPER_CLAIMS["energy"]
    add(where, f'"{wording}"', "electrical energy, ASMCU vs ASMCIG, experiment", stated,
        p5["asmcu"]["energy_J"] / p5["asmcig"]["energy_J"] - 1, change(t["asmcu"], t["asmcig"], energy))
    add("V.C (the premise of the 2 %)", '"similar tracking performance" of ASMCIG and ASMCU',
        "max abs e, sum of both axes, ASMCU vs ASMCIG, experiment", None,
        _paper_sum(p5, "asmcu", "max") / _paper_sum(p5, "asmcig", "max") - 1, change(t["asmcu"], t["asmcig"], max_sum))
    add("V.C", '"the control input standard deviation for ASMCIG increased from 55.00 to 62.97 N"',
        "std u, mean of the axes, ASMCIG vs ASMC, experiment", None,
        p5["asmcig"]["std_u_N"] / p5["asmc"]["std_u_N"] - 1, change(t["asmcig"], t["asmc"], std_u))
    add("V.C", '"the total energy consumed by the ASMCIG increased from 44.3 J to 45.9 J"',
        "electrical energy, ASMCIG vs ASMC, experiment", None,
        p5["asmcig"]["energy_J"] / p5["asmc"]["energy_J"] - 1, change(t["asmcig"], t["asmc"], energy))
    sim = {c: [r.sim[c]] for c in SIM_CONTROLLERS}
    add("V.B, Table 4", '"with the ASMC, the tracking error is larger in both axes"',
        "mean abs e, sum of both axes, ASMCU vs ASMC, simulation", None,
        _paper_sum(p4, "asmcu", "mean") / _paper_sum(p4, "asmc", "mean") - 1,
        change(sim["asmcu"], sim["asmc"], mean_sum))
    add("V.B, Table 4", '"the tracking performance of the ASMCU is slightly better than that of the SMCU"',
        "max abs e, sum of both axes, ASMCU vs SMCU, simulation (the means are equal in Table 4)", None,
        _paper_sum(p4, "asmcu", "max") / _paper_sum(p4, "smcu", "max") - 1, change(sim["asmcu"], sim["smcu"], max_sum))
    fast = {c: [r.fast[c][0]] for c in FIG17_CONTROLLERS}
    add("VI, Fig. 17", '"the average tracking error could be reduced by 67.9 %"',
        "mean abs e, sum of both axes, ASMCU vs ASMC, 200 mm/s, simulation", PAPER_FIG17_CHANGE["mean"], None,
        change(fast["asmcu"], fast["asmc"], mean_sum))
    add("VI, Fig. 17", '"the absolute maximum tracking error could be reduced by 35.5 %"',
        "max abs e, sum of both axes, ASMCU vs ASMC, 200 mm/s, simulation", PAPER_FIG17_CHANGE["max"], None,
        change(fast["asmcu"], fast["asmc"], max_sum))
    head = ["where", "the paper says", "measured as", "paper, stated", "paper, from its table", "twin",
            "reproduced?"]
    return markdown_table(head, rows)


def _axis_pair(report: dict, key: str) -> str:
    return ", ".join(f"{report['axes'][a][key] * UM:.3f}" for a in AXES)


def fig16_table(r: Results) -> list[str]:
    head = ["plant", "Je, Be", *(f"{c.upper()} mean x1, x2 [um]" for c in FIG16_CONTROLLERS),
            *(f"{c.upper()} max x1, x2 [um]" for c in FIG16_CONTROLLERS)]
    rows = [["nominal", "x 1, x 1", *(_axis_pair(r.sim[c], "mean_abs_error_m") for c in FIG16_CONTROLLERS),
             *(_axis_pair(r.sim[c], "max_abs_error_m") for c in FIG16_CONTROLLERS)]]
    for v, (fj, fb) in VARIANTS.items():
        rows.append([f"`{variant_path(v).name}`", f"x {fj:g}, x {fb:g}",
                     *(_axis_pair(r.variants[v, c][0], "mean_abs_error_m") for c in FIG16_CONTROLLERS),
                     *(_axis_pair(r.variants[v, c][0], "max_abs_error_m") for c in FIG16_CONTROLLERS)])
    return markdown_table(head, rows)


def fig17_table(r: Results) -> list[str]:
    rows = []
    for key, short in (("mean_abs_error_m", "mean"), ("max_abs_error_m", "max")):
        for axis in (*AXES, None):
            get = error(key, axis)
            a, b = get(r.fast["asmc"][0]), get(r.fast["asmcu"][0])
            rows.append([f"{short} abs e", axis or "both (sum)", f"{a * UM:.3f}", f"{b * UM:.3f}",
                         f"{get(r.fast['smcu'][0]) * UM:.3f}", _pct(b / a - 1),
                         _pct(PAPER_FIG17_CHANGE[short]) if axis is None else "-"])
    return markdown_table(["metric", "axis", "ASMC [um]", "ASMCU [um]", "SMCU [um]", "ASMCU vs ASMC, twin",
                           "paper"], rows)


def circle_table(r: Results, scenario: str) -> list[str]:
    rows = []
    asmc = r.circle[scenario, "asmc"][0]["contour"]["max_contour_error_m"]
    for c in SIM_CONTROLLERS:
        m = r.circle[scenario, c][0]["contour"]
        rows.append([c, *(f"{m[k] * UM:.3f}" for k in ("max_abs_radial_error_m", "circular_deviation_m",
                                                         "mean_contour_error_m", "max_contour_error_m",
                                                         "max_tracking_error_m")),
                     f"{m['max_contour_error_m'] / asmc:.2f}"])
    return markdown_table(["controller", "max abs radial error [um]", "circular deviation [um]",
                           "mean contour error [um]", "max contour error [um]", "max tracking error (vector) [um]",
                           "max contour / ASMC"], rows)


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def _max_time(report: dict) -> str:
    return ", ".join(f"{report['axes'][a]['max_abs_error_time_s']:.3f}" for a in AXES)


def _lower(a: float, b: float) -> str:
    return "lower" if a < b else "higher"


def draw_figures(r: Results, directory: Path) -> dict[str, Path]:
    """Every figure of the report, by its short name."""
    d, f = directory, {}
    sim, exp = r.sim_series, r.exp_series
    refs = {"nominal": sim["asmcu"], "high-speed": r.fast["asmcu"][1], "circle": r.circle["paper-sim", "asmcu"][1]}
    f["3"] = figures.time_series(d / "fig03-reference-positions.png", "Fig. 3: reference positions", refs,
                                 "ref/pos_m", "x_r [mm]", 1e3)
    f["4"] = figures.time_series(d / "fig04-reference-velocities.png", "Fig. 4: reference velocities", refs,
                                 "ref/vel_m_s", "dx_r/dt [mm/s]", 1e3)
    three = {c.upper(): sim[c] for c in ("asmc", "smcu", "asmcu")}
    f["6"] = figures.time_series(d / "fig06-sim-tracking-error.png", "Fig. 6: tracking error, simulation", three,
                                 "error_m", "e [um]", UM)
    f["7"] = figures.time_series(d / "fig07-sim-control-input.png", "Fig. 7: control input, simulation", three,
                                 "force_cmd_N", "u [N]")
    two = {c.upper(): exp[c] for c in ("asmc", "asmcu")}
    f["8"] = figures.time_series(d / "fig08-exp-tracking-error.png", "Fig. 8: tracking error, experiment (trial 1)",
                                 two, "error_m", "e [um]", UM)
    f["9"] = figures.per_trial(d / "fig09-exp-max-error-per-trial.png", "Fig. 9: maximum tracking error per trial",
                               [(a, {c.upper(): [tr["axes"][a]["max_abs_error_m"] * UM for tr in r.trials[c]]
                                     for c in ("asmc", "asmcu")}) for a in AXES], "max abs e [um]")
    f["10"] = figures.time_series(d / "fig10-exp-control-input.png", "Fig. 10: control input, experiment (trial 1)",
                                  two, "force_cmd_N", "u [N]")
    f["11"] = figures.time_series(d / "fig11-uncertainty-state.png", "Fig. 11: uncertainty state z, ASMCU, experiment",
                                  {"ASMCU": exp["asmcu"]}, "ctrl/z_m", "z [mm]", 1e3)
    f["12"] = figures.time_series(d / "fig12-adaptive-gain-mu.png", "Fig. 12: adaptive gain mu (eq. 21), ASMCU, "
                                  "experiment", {"ASMCU": exp["asmcu"]}, "ctrl/mu_m_s2", "mu [m/s^2]")
    f["12b"] = figures.time_series(d / "fig12b-adaptive-gain-k-hat.png", "Adaptive gain k_hat (eq. 13), experiment",
                                   two, "ctrl/k_hat_1_s", "k_hat [1/s]")
    f["13"] = figures.per_trial(d / "fig13-energy-per-trial.png", "Fig. 13: energy consumption per trial",
                                [("", {c.upper(): [energy(tr) for tr in r.trials[c]]
                                       for c in ("asmc", "asmcig", "asmcu")})], "energy, both axes [J]")
    similar = {c.upper(): exp[c] for c in ("asmc", "asmcig", "asmcu")}
    f["14"] = figures.time_series(d / "fig14-exp-tracking-error-similar.png", "Fig. 14: tracking error, ASMC, ASMCIG "
                                  "(lambda 2000), ASMCU, experiment", similar, "error_m", "e [um]", UM)
    f["15"] = figures.time_series(d / "fig15-exp-control-input-similar.png", "Fig. 15: control input, ASMC, ASMCIG, "
                                  "ASMCU, experiment", similar, "force_cmd_N", "u [N]")
    plants = {"nominal": sim["asmcu"], **{v: r.variants[v, "asmcu"][1] for v in VARIANTS}}
    f["16"] = figures.time_series(d / "fig16-parameter-change.png", "Fig. 16: ASMCU tracking error, plant Je and Be "
                                  "changed by +-10 %", plants, "error_m", "e [um]", UM)
    f["17"] = figures.time_series(d / "fig17-high-speed.png", "Fig. 17: tracking error at 200 mm/s, simulation",
                                  {c.upper(): r.fast[c][1] for c in ("asmc", "asmcu")}, "error_m", "e [um]", UM)
    for sc in CIRCLE_SCENARIOS:
        worst = max(abs(r.circle[sc, c][0]["contour"]["max_abs_radial_error_m"]) for c in SIM_CONTROLLERS)
        mag = 10 ** math.floor(math.log10(0.15 * CIRCLE_RADIUS_M / worst)) if worst > 0 else 1.0
        f[f"circle-{sc}"] = figures.circle(
            d / f"contour-circle-{sc}.png", f"Contouring test, {sc}: {CIRCLE_RADIUS_M * 1e3:g} mm circle at "
            f"{CIRCLE_FEED_M_S * 1e3:g} mm/s", {c.upper(): r.circle[sc, c][1] for c in SIM_CONTROLLERS},
            CIRCLE_CENTRE_M, CIRCLE_RADIUS_M, mag)
    return f


def _img(path: Path, out_dir: Path, alt: str) -> str:
    return f"![{alt}]({path.relative_to(out_dir).as_posix()})"


def report_lines(r: Results, figs: dict[str, Path], out_dir: Path, command: str, wall_s: float,
                 seeds: int) -> list[str]:
    """The text of results.md."""
    sim, t = r.sim, r.trials
    s0 = sim["asmcu"]

    def img(key, alt):
        return _img(figs[key], out_dir, alt)

    def trial_mean(name, getter):
        return mean_over(t[name], getter)

    def per_axis(value, fmt):
        return ", ".join(format(value(a), fmt) for a in AXES)

    u = r.exp_series["asmcu"]

    def z_peak(axis):
        return float(np.abs(u[f"{axis}/ctrl/z_m"]).max())
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    lines = [
        "# The paper's sections V and VI in the twin",
        "",
        provenance(command) + f" Machine: {_machine()}. Wall time of the whole command: {wall_s:.0f} s "
        f"({len(build_jobs(None, seeds))} runs in parallel processes).",
        "",
        "Every number, table and figure below is written by this command; nothing is pasted by hand. "
        "The paper's values are in parentheses or in their own column. The reference trajectories are a "
        "reconstruction (the paper's Figs. 3-4 are not available; docs/model.md), so absolute errors and "
        "energies differ from the paper's; the claims to compare are the ratios between controllers. "
        "Errors are those of the encoder measurement, the paper's (\"Maximum\" = max |e|, \"Average\" = "
        "mean |e| over the run, per axis).",
        "",
        *what_changed(r),
        "",
        "## The paper's claims",
        "",
        "The abstract and conclusion make three quantitative claims, all from the experiment (Table 5), all "
        "against the ASMC of the prior work except the energy, which is against ASMCIG (ASMC with lambda "
        "raised to 2000 for a similar tracking performance). The paper's 33.33 % is the change of the sum "
        "of both axes' average errors in Table 5 (0.012 mm to 0.008 mm), its 64 % that of the maxima; the "
        "twin's figures are measured the same way, over the means of the trials. A claim counts as "
        "reproduced when the twin's change goes the same way and is within a factor of two of the paper's "
        "size (half to twice); the same way but outside that is \"partly\". The "
        "rows below the first three are the comparisons the paper makes in sections V and VI.",
        "",
        *claims_table(r),
        "",
        "Where the twin disagrees: its maximum errors are set by the start-up transient, where the axes "
        "break away from static friction (in the experiment ASMC's maxima occur at t = "
        f"{per_axis(lambda a: spread([tr['axes'][a]['max_abs_error_time_s'] for tr in t['asmc']]), 's')} s, "
        f"ASMCU's at {per_axis(lambda a: spread([tr['axes'][a]['max_abs_error_time_s'] for tr in t['asmcu']]), 's')}"
        " s, x1 and x2, mean [min, max] over the trials; x2 starts at 0.2 s). Both controllers' maxima "
        "fall in that transient, and ASMCU's stay close to ASMC's "
        f"({trial_mean('asmcu', max_sum) / trial_mean('asmc', max_sum):.2f} of them, both axes summed; "
        f"ASMCIG's raised lambda reaches {trial_mean('asmcig', max_sum) / trial_mean('asmc', max_sum):.2f}), "
        "and the maximum-error claim is only partly reproduced. The energy claim's premise, similar "
        "tracking, does not hold in the twin: ASMCU's average error is "
        f"{trial_mean('asmcu', mean_sum) / trial_mean('asmcig', mean_sum):.2f} of ASMCIG's and its maximum "
        f"{trial_mean('asmcu', max_sum) / trial_mean('asmcig', max_sum):.2f} of it; and the twin's ASMCIG "
        "costs far more extra energy than the "
        "paper's, with a std(u) raised as much as the paper's (Figs. 13, 15). In simulation ASMCU's mean and "
        f"maximum errors are {mean_sum(sim['asmcu']) / mean_sum(sim['smcu']):.2f} and "
        f"{max_sum(sim['asmcu']) / max_sum(sim['smcu']):.2f} of SMCU's (both axes summed), where the paper has "
        "ASMCU slightly ahead.",
        "",
        "## Table 4: simulation (paper-sim)",
        "",
        f"Reproduces Table 4 (\"Summary of simulation results\"): trajectory `{s0['trajectory']}` "
        f"({s0['simulated_s']:.2f} s), d = {s0['disturbance_N']} N, ideal measurement, Table 2 gains; ASMCIG "
        "and the P-PI `cascade` baseline beside the paper's three. Energy: both axes, eqs. (27)-(30) with the "
        "current the drive applied, signed as in the paper; eq. (31): what the motion itself needs; no regen.: "
        "braking power discarded. `scripts/paper_sim.py` adds the ablation of the paper's ambiguous readings.",
        "",
        *table4(sim),
        "",
        *ratios(sim),
        "",
        f"What the twin shows: ASMCU's mean error is {mean_sum(sim['asmcu']) / mean_sum(sim['asmc']):.2f} of ASMC's "
        f"(paper {sum(PAPER_TABLE4['asmcu']['mean']) / sum(PAPER_TABLE4['asmc']['mean']):.2f}, both axes summed), "
        f"and {_lower(mean_sum(sim['asmcu']), mean_sum(sim['smcu']))} than SMCU's "
        f"({mean_sum(sim['asmcu']) * UM:.3f} against {mean_sum(sim['smcu']) * UM:.3f} um summed; the paper "
        "has them equal and ASMCU's maximum slightly lower). The maxima occur at t = "
        f"{_max_time(sim['asmc'])} s (ASMC, x1, x2) and {_max_time(sim['asmcu'])} s (ASMCU); x1 starts at 0 and "
        "x2 at 0.2 s, where each breaks away from static friction. The energy differs little "
        f"between the sliding-mode controllers (ASMCU / ASMC = {energy(sim['asmcu']) / energy(sim['asmc']):.4f}, "
        f"paper {PAPER_TABLE4['asmcu']['energy_J'] / PAPER_TABLE4['asmc']['energy_J']:.4f}); the reconstructed "
        f"motion alone needs {sim['asmc']['energy_motion_J']:.1f} J against the paper's 20.9 J total.",
        "",
        f"## Table 5: experiment (paper-experiment, {seeds} trials)",
        "",
        "Reproduces Table 5 (\"Summary of experimental results\") and the std(u) of section V.C: realistic "
        "profile (17-bit encoder, differentiated velocity, current loop, noise; docs/realism.md), Table 3 gains "
        f"(ASMCIG lambda 2000), seeds 0-{seeds - 1}. Each cell: mean [min, max] over the trials; the paper's "
        "values in parentheses (errors in um; ASMCIG's printed means cannot be right and are left out; the "
        "paper's std(u) is one number per controller, shown in the x1 column).",
        "",
        *table5(t),
        "",
        *table5_ratios(t),
        "",
        f"What the twin shows: the absolute errors are smaller than the paper's (ASMC max "
        f"{spread([tr['axes']['x2']['max_abs_error_m'] for tr in t['asmc']], UM)} um on x2 against 63 um): the "
        "twin's plant is exactly the model the controllers assume, apart from d and the sensor and drive "
        "profile, while the real machine is not. ASMCU's mean error is "
        f"{trial_mean('asmcu', mean_sum) / trial_mean('asmc', mean_sum):.2f} of ASMC's and its maximum "
        f"{trial_mean('asmcu', max_sum) / trial_mean('asmc', max_sum):.2f} (both axes summed, trial means); "
        f"ASMCIG's std(u) is {trial_mean('asmcig', std_u) / trial_mean('asmc', std_u):.3f} of ASMC's (paper "
        f"{PAPER_TABLE5['asmcig']['std_u_N'] / PAPER_TABLE5['asmc']['std_u_N']:.3f}).",
        "",
        "## Figs. 3-4: reference positions and velocities",
        "",
        "Reproduces Figs. 3 (\"Reference positions\") and 4 (\"Reference velocities\"), as reconstructed: "
        "`nominal` (100 mm/s), `high-speed` (the same path at 200 mm/s, Fig. 17) and the `circle` of the "
        "contouring test, recorded by the runs.",
        "",
        img("3", "Fig. 3"), "", img("4", "Fig. 4"),
        "",
        "## Figs. 6-7: simulated tracking errors and control inputs",
        "",
        "Reproduces Figs. 6 (\"Simulation results of tracking error\") and 7 (\"... of control input signal\"), "
        "ASMC, SMCU and ASMCU in paper-sim. The paper shows ASMC's error larger on both axes and the "
        "compensated controllers' inputs slightly larger. In the twin ASMC's mean error is "
        f"{mean_sum(sim['asmc']) / mean_sum(sim['asmcu']):.1f} times ASMCU's (both axes summed); ASMC carries a "
        "near-constant error through the run where SMCU and ASMCU settle near zero once the compensator has "
        "taken up the disturbance. The inputs are set by the motion (inertia, friction, d): ASMCU's std(u) is "
        f"{per_axis(lambda a: sim['asmcu']['axes'][a]['input_std_N'] / sim['asmc']['axes'][a]['input_std_N'], '.4f')}"
        " of ASMC's (x1, x2).",
        "",
        img("6", "Fig. 6"), "", img("7", "Fig. 7"),
        "",
        "## Figs. 8-10: experimental tracking error, maximum error per trial, control input",
        "",
        "Reproduces Figs. 8 (\"Experimental results of tracking error\", one trial), 9 (\"... of maximum "
        "tracking error\", every trial) and 10 (\"Control input signal\"), ASMC against ASMCU in "
        "paper-experiment. Trial 1 is seed 0. The twin's trials differ only by the sensor and drive noise, "
        "so its spread between trials is small.",
        "",
        img("8", "Fig. 8"), "", img("9", "Fig. 9"), "", img("10", "Fig. 10"),
        "",
        "## Figs. 11-12: uncertainty states and adaptive gains",
        "",
        "Reproduces Figs. 11 (\"Uncertainty state\", z of eqs. 14-19) and 12 (\"Controller gain mu\", eq. 21, "
        "mu(0) = 0), ASMCU in paper-experiment, trial 1; the second figure adds the sliding-mode gain k_hat "
        "of eq. (13) of ASMC and ASMCU. The paper says the uncertainty states converge to zero and mu "
        "reaches large final values. In the twin the largest |z| is "
        f"{per_axis(lambda a: z_peak(a) * 1e3, '.2f')} mm (x1, x2) and z ends at "
        f"{per_axis(lambda a: u[f'{a}/ctrl/z_m'][-1] * 1e3, '.2f')} mm: "
        + ("it returns close to zero (below a tenth of its peak) on both axes" if all(
            abs(u[f"{a}/ctrl/z_m"][-1]) < 0.1 * z_peak(a) for a in AXES) else
           "it has not returned to zero by the end of the run, unlike the paper's")
        + f"; mu grows from 0 to {per_axis(lambda a: u[f'{a}/ctrl/mu_m_s2'][-1], '.3g')} m/s^2.",
        "",
        img("11", "Fig. 11"), "", img("12", "Fig. 12"), "", img("12b", "k_hat"),
        "",
        "## Fig. 13: energy per trial",
        "",
        "Reproduces Fig. 13 (\"Energy consumption\", five trials): the paper's ASMCIG consumes more than "
        "ASMC and ASMCU in every trial. In the twin, trials in which ASMCIG consumes the most: "
        f"{sum(energy(g) > max(energy(a), energy(u)) for g, a, u in zip(t['asmcig'], t['asmc'], t['asmcu']))} "
        f"of {seeds}; ASMCU against ASMCIG: {_pct(change(t['asmcu'], t['asmcig'], energy))} (paper "
        f"{_pct(PAPER_TABLE5['asmcu']['energy_J'] / PAPER_TABLE5['asmcig']['energy_J'] - 1)}).",
        "",
        img("13", "Fig. 13"),
        "",
        "## Figs. 14-15: similar tracking performance",
        "",
        "Reproduces Figs. 14 (\"Experimental results of tracking error under similar tracking performance\") "
        "and 15 (\"Control input signal under similar tracking performance\"): ASMC, ASMCIG (lambda 2000) and "
        "ASMCU, trial 1. The paper's ASMCIG input chatters more; in the twin its std(u) is "
        f"{trial_mean('asmcig', std_u):.2f} N against ASMC's {trial_mean('asmc', std_u):.2f} N and ASMCU's "
        f"{trial_mean('asmcu', std_u):.2f} N (trial means, mean of the axes).",
        "",
        img("14", "Fig. 14"), "", img("15", "Fig. 15"),
        "",
        "## Fig. 16: Je and Be of the plant changed by 10 %",
        "",
        "Reproduces Fig. 16 (\"Simulation results under changing parameters (Je and Be are changed by 10 %)\"): "
        "paper-sim on four plant variants, the combinations of Je and Be x 1.1 and x 0.9, made as MJCF files "
        "in `models/` by `scripts/make_variants.py` (every inertial's mass and inertia, every joint's damping "
        "scaled; `tests/test_variants.py` checks the lumped Je and Be are exactly +-10 %). The controllers "
        "keep the nominal Table 1 values. The paper concludes that the proposed controller still performs "
        "well; in the twin ASMCU's worst mean error over the variants is "
        f"{max(mean_sum(r.variants[v, 'asmcu'][0]) for v in VARIANTS) / mean_sum(sim['asmcu']):.2f} of its "
        "nominal one and "
        f"{max(mean_sum(r.variants[v, 'asmcu'][0]) for v in VARIANTS) / mean_sum(sim['asmc']):.2f} of "
        "ASMC's on the nominal plant (both axes summed).",
        "",
        *fig16_table(r),
        "",
        img("16", "Fig. 16"),
        "",
        "## Fig. 17: high speed (200 mm/s)",
        "",
        "Reproduces Fig. 17 (\"Simulation results under high speed (200 mm/s)\"): paper-sim on `high-speed`. "
        "The paper reports ASMCU's average error 67.9 % and maximum 35.5 % below ASMC's, without saying per "
        "axis or overall; both are shown.",
        "",
        *fig17_table(r),
        "",
        img("17", "Fig. 17"),
        "",
        "## Contouring: a circle interpolated by both axes (beyond the paper)",
        "",
        f"The paper names contouring as future work. ISO 230-4 style circular test: radius "
        f"{CIRCLE_RADIUS_M * 1e3:g} mm, feed {CIRCLE_FEED_M_S * 1e3:g} mm/s ({CIRCLE_FEED_M_S * 60:g} m/min), "
        f"counter-clockwise from the home position (the bottom of the circle, centre "
        f"({CIRCLE_CENTRE_M[0] * 1e3:g}, {CIRCLE_CENTRE_M[1] * 1e3:g}) mm), the feed ramped up and down along "
        f"the circle in {CIRCLE_RAMP_S:g} s (`circle` in twin/reference/trajectory.py), centripetal acceleration "
        f"{CIRCLE_FEED_M_S ** 2 / CIRCLE_RADIUS_M:.2f} m/s^2; each axis reverses at speed twice per turn. "
        "Evaluated on the true table position over the full revolution at constant feed: the radial error is "
        "|p - c| - R, the circular deviation its range (max - min, about the nominal centre), the contour error "
        "the distance to the reference path (twin/reference/contour.py), the tracking error the vector distance to the "
        "reference point at the same time (it also counts the lag along the path).",
        "",
    ]
    for sc in CIRCLE_SCENARIOS:
        lines += [f"### {sc}", "", *circle_table(r, sc), "", img(f"circle-{sc}", f"circle, {sc}"), ""]
    return lines + calibrated_lines(r, seeds) + machine_lines(r, seeds)


def _calibration(scenario: str) -> str:
    """What the calibration of ``scenario``'s file fitted, from its report (PARAMS.json beside it)."""
    path = CALIBRATED[scenario]
    report = json.loads(path.with_suffix(".json").read_text())
    fitted = ", ".join(f"{n} = {v:.4g} (shipped {report['base_constants'][n]:.4g})"
                       for n, v in report["fitted_constants"].items())
    hits = ", ".join(f"{k} {v * UM:.3g} um ({report['ratio_to_target'][k]:.2f} x the target)"
                     for k, v in report["metrics"].items())
    return (f"`{path.relative_to(DEFAULT_PARAMS_FILE.parent.parent)}`: {fitted}; J = {report['J']:.3g} after "
            f"{len(report['evaluations'])} evaluations. ASMC then gives {hits}.")


def per_axis_max(trials: Sequence[dict]) -> str:
    """Each axis's max |e| [um], the mean over the trials."""
    return ", ".join(f"{np.mean([t['axes'][a]['max_abs_error_m'] for t in trials]) * UM:.2f}" for a in AXES)


def calibrated_lines(r: Results, seeds: int) -> list[str]:
    """Tables 4 and 5 and the claims with the open constants calibrated on ASMC alone."""
    cal = r.calibrated
    if cal is None:
        return ["## Calibrated on ASMC", "", "The calibrated parameter files are missing (control/calibrated/); "
                "`python -m twin.calibrate` writes them (docs/calibration.md).", ""]
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    t, d = cal.trials, r.trials
    return [
        "## Calibrated on ASMC",
        "",
        "The paper leaves the constants e_max, kbar, xi, eps, varpi and zeta open. `python -m twin.calibrate` "
        "fits those of eq. (13) to the ASMC row alone, of Table 4 for the simulation and of Table 5 for the "
        "experiment (docs/calibration.md); every other row is then a prediction of the same constants, never "
        "fitted. The constants:",
        "",
        f"- simulation: {_calibration('paper-sim')}",
        f"- experiment: {_calibration('paper-experiment')}",
        "",
        "### Table 4, calibrated on its ASMC row",
        "",
        *table4(cal.sim),
        "",
        *ratios(cal.sim),
        "",
        f"### Table 5, calibrated on its ASMC row ({seeds} trials)",
        "",
        *table5(t),
        "",
        *table5_ratios(t),
        "",
        "### The claims, calibrated",
        "",
        *claims_table(cal),
        "",
        "What the predictions show: with the calibrated constants, ASMCU's mean error in the experiment is "
        f"{mean_sum(t['asmcu'][0]) / mean_sum(t['asmc'][0]):.2f} of ASMC's in trial 1 (default constants "
        f"{mean_sum(d['asmcu'][0]) / mean_sum(d['asmc'][0]):.2f}; paper "
        f"{_paper_sum(PAPER_TABLE5, 'asmcu', 'mean') / _paper_sum(PAPER_TABLE5, 'asmc', 'mean'):.2f}), its maximum "
        f"{max_sum(t['asmcu'][0]) / max_sum(t['asmc'][0]):.2f} (default "
        f"{max_sum(d['asmcu'][0]) / max_sum(d['asmc'][0]):.2f}; paper "
        f"{_paper_sum(PAPER_TABLE5, 'asmcu', 'max') / _paper_sum(PAPER_TABLE5, 'asmc', 'max'):.2f}), both axes summed. "
        f"The predicted maxima are {per_axis_max(t['asmcig'])} um for ASMCIG (paper "
        f"{', '.join(f'{v * 1e3:g}' for v in PAPER_TABLE5['asmcig']['max'])} um), the same law as ASMC with a larger "
        f"lambda, and {per_axis_max(t['asmcu'])} um for ASMCU (paper "
        f"{', '.join(f'{v * 1e3:g}' for v in PAPER_TABLE5['asmcu']['max'])} um). The constants that make ASMC as "
        "inaccurate as the paper's (a lowest gain varpi near 2 1/s lets its k_hat collapse) carry over to ASMCIG, "
        "but ASMCU's compensator (eqs. 14-22) takes over what k_hat no longer does, and it stays near its default "
        "accuracy. So the open constants explain ASMC's row and much of ASMCIG's, not the paper's ASMCU row: "
        "errors that every controller of the paper shows need what the Table 1 plant lacks (the machine "
        "model, docs/model.md, is the place to look), and the claims table above inherits that. The constants "
        "fit ASMC's row only as far as its J says: where ASMC itself stays off its target, the predicted rows "
        "inherit that too.",
        "",
    ]


PREVIOUS_TABLE4_UM = {"asmc": (1.121, 1.284, 0.731, 0.721), "asmcu": (1.067, 0.580, 0.075, 0.142)}
"""The previous version's paper-sim results (max x1, max x2, mean x1, mean x2 [um]), before the exact stick:
history, quoted to say what changed."""


def what_changed(r: Results) -> list[str]:
    """Why these numbers differ from the previous version's."""
    def now(c):
        a = r.sim[c]["axes"]
        return tuple(a[x][k] * UM for k in ("max_abs_error_m", "mean_abs_error_m") for x in AXES)

    def cells(values):
        return f"max {values[0]:.3f} / {values[1]:.3f}, mean {values[2]:.3f} / {values[3]:.3f} um"

    return [
        "## What changed in this version, and why",
        "",
        "The Table 1 plant now sticks exactly, as eq. (3)'s set-valued Coulomb friction does (docs/model.md, "
        "\"Exact stick\"): MuJoCo's NoSlip post-solver, each rigid axis's friction on one joint, encoder velocities "
        "below 1 pm/s read as 0, and a 50 us timestep. Before, the soft friction constraint let a resting axis creep "
        "at nm/s, eq. (12)'s L*sign(xd) read the creep as motion and kicked the table (x2 held about 0.6 um off "
        "while its reference rested). The twin now agrees with an exact stick-slip solution of eq. (3) driven by the "
        "same controllers (tests/test_exact_stick.py: max within 10 %, mean within 20 %). In paper-sim (x1 / x2): "
        f"ASMC {cells(PREVIOUS_TABLE4_UM['asmc'])} before, {cells(now('asmc'))} now; ASMCU "
        f"{cells(PREVIOUS_TABLE4_UM['asmcu'])} before, {cells(now('asmcu'))} now. The x2 ratios ASMCU/ASMC, which "
        "were an artefact of the creep (max 0.45, mean 0.20), are now those of the table below. A second plant, "
        "the machine model, is new: its tables are at the end.",
    ]


def true_error_table(reports: dict[str, dict]) -> list[str]:
    """Measured (encoder) against true (table) errors per controller and axis [um]."""
    rows = [[c, *(f"{reports[c]['axes'][a][k] * UM:.3f}" for a in AXES
                  for k in ("max_abs_error_m", "table_max_abs_error_m", "mean_abs_error_m", "table_mean_abs_error_m"))]
            for c in reports]
    head = ["controller", *(f"{a} {what}" for a in AXES for what in ("max", "true max", "mean", "true mean"))]
    return markdown_table(head, rows)


def machine_lines(r: Results, seeds: int) -> list[str]:
    """Tables 4 and 5 on the machine model, beside the Table 1 plant's."""
    ms, mt = r.machine_sim, r.machine_trials
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    return [
        "## Tables 4 and 5 on the machine model",
        "",
        "The same runs on `models/feed_drive_xy_machine.xml`: the Table 1 plant plus axial compliance of the "
        "screws (150 / 120 N/um, first axial modes near 433 / 537 Hz), LuGre guideway friction (static 1.3 x "
        "Coulomb, Stribeck velocity 5 mm/s), motor cogging (24 per revolution), a once-per-lead nut torque and a "
        "1.5 kHz current loop (docs/model.md, \"The machine model\"). The controllers still assume eq. (3) "
        "with Table 1's values. The encoder is on the motor: \"true\" is the table's own error, after the "
        "screw's deflection, which the controllers do not see.",
        "",
        "### Simulation (paper-sim)",
        "",
        *table4(ms),
        "",
        *ratios(ms),
        "",
        *true_error_table(ms),
        "",
        f"ASMCU's mean error is {mean_sum(ms['asmcu']) / mean_sum(ms['asmc']):.2f} of ASMC's on the machine "
        f"model against {mean_sum(r.sim['asmcu']) / mean_sum(r.sim['asmc']):.2f} on the Table 1 plant (both "
        f"axes summed); its maximum {max_sum(ms['asmcu']) / max_sum(ms['asmc']):.2f} against "
        f"{max_sum(r.sim['asmcu']) / max_sum(r.sim['asmc']):.2f}.",
        "",
        f"### Experiment (paper-experiment, {seeds} trials)",
        "",
        *table5(mt),
        "",
        *table5_ratios(mt),
        "",
    ]


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=positive("s"), default=None,
                   help="simulated seconds of every run (default: each trajectory's own; shorter for a quick check)")
    p.add_argument("--seeds", type=integer(1), default=5, help="trials per controller in the experiment (default: 5)")
    p.add_argument("--processes", type=integer(1), default=os.cpu_count() or 1,
                   help="worker processes (default: one per core)")
    p.add_argument("--out", type=Path, default=DOCS, metavar="DIR",
                   help="where results.md and figures/ go (default: docs/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return guarded(parser.prog, lambda: _reproduce(args, argv), "; nothing written")


def _reproduce(args: argparse.Namespace, argv: list[str] | None) -> int:
    """The runs, the figures and the report (a diverged run is a SimulationError: exit 1)."""
    start = time.perf_counter()
    command = " ".join(["python -m twin.reproduce", *(sys.argv[1:] if argv is None else argv)])
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        if not os.access(args.out, os.W_OK):
            raise TwinError(f"{args.out}: cannot write there")
        if not DEFAULT_MODEL.is_file():
            raise TwinError(f"{DEFAULT_MODEL}: the shipped model is missing")
        jobs = build_jobs(args.duration, args.seeds)
        results = Results(run_jobs(jobs, args.processes, progress=not args.no_progress), args.seeds)
        figs = draw_figures(results, args.out / "figures")
        lines = report_lines(results, figs, args.out, command, time.perf_counter() - start, args.seeds)
        write_report(args.out / "results.md", lines)
    except OSError as exc:
        raise TwinError(f"{exc.filename or args.out}: {exc.strerror or exc}") from None
    return 0

if __name__ == "__main__":
    sys.exit(main())
