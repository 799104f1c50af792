"""The reproduction's report: its figures, and its prose (the Markdown templates in
twin/paper/templates/) with the numbers and tables of the analysis (twin.paper.analysis) filled in."""

from __future__ import annotations

import math
from pathlib import Path
from string import Template

from twin.paper import figures, labels
from twin.paper.analysis import (
    Results,
    calibrated_fields,
    circle_table,
    machine_fields,
    results_fields,
    what_changed_fields,
)
from twin.paper.jobs import CIRCLE_SCENARIOS
from twin.paper.labels import FORMATS
from twin.paper.numbers import SIM_CONTROLLERS, UM, energy
from twin.plant.feed_drive import AXES
from twin.plant.model_files import VARIANTS
from twin.reference.trajectory import CIRCLE_CENTRE_M, CIRCLE_FEED_M_S, CIRCLE_RADIUS_M

TEMPLATES = Path(__file__).resolve().parent / "templates"
"""The report's prose: results.md and its parts; ``${name}`` is a field of the analysis."""
PAPER_TRIALS = 5
"""Trials per controller of the paper's experiment (Table 5): the seeds of a full run."""
ERROR, INPUT = "tracking error e [µm]", "control input u [N]"
"""The y labels of most figures."""


def render(template: str, fields: dict[str, str]) -> str:
    """``templates/<template>.md`` with its fields filled in (a field missing from ``fields`` raises KeyError)."""
    return Template((TEMPLATES / f"{template}.md").read_text()).substitute(fields)


def results_text(r: Results, figs: dict[str, Path], out_dir: Path, command: str, wall_s: float, seeds: int,
                 duration_s: float | None = None) -> str:
    """The text of results.md (``duration_s``: the --duration of the runs, None for each trajectory's own)."""
    circles = [render("circle_scenario", {
        "scenario": sc, "circle_table": "\n".join(circle_table(r, sc)),
        "circle_image": f"![circle, {sc}]({_relative(figs[f'circle-{sc}'], out_dir)})"}) for sc in CIRCLE_SCENARIOS]
    calibrated = render("calibrated", calibrated_fields(r, seeds)) if r.calibrated else render("calibrated_missing", {})
    banner = reduced_banner(duration_s, seeds)
    return render("results", {**results_fields(r, figs, out_dir, command, wall_s, seeds),
                              "reduced_banner": banner,
                              # what changed compares full runs: a reduced run's numbers are not comparable
                              "what_changed": "" if banner else render("what_changed", what_changed_fields(r)),
                              "circle_sections": "\n".join(circles), "calibrated": calibrated,
                              "machine": render("machine", machine_fields(r, seeds))})


def reduced_banner(duration_s: float | None, seeds: int) -> str:
    """The warning at the top of a report whose runs are shorter or fewer than the paper's ("" for a full run),
    with the blank lines around it."""
    cuts = ([f"every run cut to {duration_s:g} s of simulated time (--duration)"] if duration_s is not None else []) \
        + ([f"{seeds} trial{'s' if seeds != 1 else ''} per controller instead of the paper's {PAPER_TRIALS} (--seeds)"]
           if seeds != PAPER_TRIALS else [])
    if not cuts:
        return ""
    return (f"\n> **Reduced run**: {'; '.join(cuts)}. Its numbers, figures and verdicts are a quick check, not "
            "comparable to the paper's full runs; `python -m twin.reproduce` without --duration and --seeds "
            "makes those.\n")


def _relative(path: Path, out_dir: Path) -> str:
    return path.relative_to(out_dir).as_posix()


def draw_figures(r: Results, directory: Path, fmt: str = FORMATS[0]) -> dict[str, Path]:
    """Every figure of the report, by its short name, as files of format ``fmt`` in ``directory``."""
    f: dict[str, Path] = {}
    sim, exp = r.sim_series, r.exp_series

    def file(name: str) -> Path:
        return directory / f"{name}.{fmt}"

    def named(series: dict, controllers) -> dict:
        return {labels.controller(c): series[c] for c in controllers}

    refs = {"nominal (100 mm/s)": sim["asmcu"], "high speed (200 mm/s, Fig. 17)": r.fast["asmcu"][1],
            "circle of the contouring test": r.circle["paper-sim", "asmcu"][1]}
    f["3"] = figures.time_series(file("fig03-reference-positions"), "Fig. 3: reference positions", refs,
                                 "ref/pos_m", "reference position x_r [mm]", 1e3)
    f["4"] = figures.time_series(file("fig04-reference-velocities"), "Fig. 4: reference velocities", refs,
                                 "ref/vel_m_s", "reference velocity dx_r/dt [mm/s]", 1e3)
    three = named(sim, ("asmc", "smcu", "asmcu"))
    f["6"] = figures.time_series(file("fig06-sim-tracking-error"), "Fig. 6: tracking error, simulation", three,
                                 "error_m", ERROR, UM)
    f["7"] = figures.time_series(file("fig07-sim-control-input"), "Fig. 7: control input, simulation", three,
                                 "force_cmd_N", INPUT)
    two = named(exp, ("asmc", "asmcu"))
    f["8"] = figures.time_series(file("fig08-exp-tracking-error"), "Fig. 8: tracking error, experiment (trial 1)",
                                 two, "error_m", ERROR, UM)
    f["9"] = figures.per_trial(file("fig09-exp-max-error-per-trial"), "Fig. 9: maximum tracking error per trial",
                               [(a, {labels.controller(c): [tr["axes"][a]["max_abs_error_m"] * UM for tr in r.trials[c]]
                                     for c in ("asmc", "asmcu")}) for a in AXES], "maximum |e| [µm]")
    f["10"] = figures.time_series(file("fig10-exp-control-input"), "Fig. 10: control input, experiment (trial 1)",
                                  two, "force_cmd_N", INPUT)
    asmcu = named(exp, ("asmcu",))
    f["11"] = figures.time_series(file("fig11-uncertainty-state"), "Fig. 11: uncertainty state z (eqs. 14-19), ASMCU, "
                                  "experiment", asmcu, "ctrl/z_m", "uncertainty state z [mm]", 1e3)
    f["12"] = figures.time_series(file("fig12-adaptive-gain-mu"), "Fig. 12: adaptive gain μ (eq. 21), ASMCU, "
                                  "experiment", asmcu, "ctrl/mu_m_s2", "adaptive gain μ [m/s²]")
    f["12b"] = figures.time_series(file("fig12b-adaptive-gain-k-hat"), "Adaptive gain k̂ (eq. 13), experiment",
                                   two, "ctrl/k_hat_1_s", r"adaptive gain $\hat{k}$ [1/s]")
    f["13"] = figures.per_trial(file("fig13-energy-per-trial"), "Fig. 13: energy consumption per trial",
                                [("", {labels.controller(c): [energy(tr) for tr in r.trials[c]]
                                       for c in ("asmc", "asmcig", "asmcu")})], "electrical energy, both axes [J]")
    similar = named(exp, ("asmc", "asmcig", "asmcu"))
    f["14"] = figures.time_series(file("fig14-exp-tracking-error-similar"), "Fig. 14: tracking error under similar "
                                  "tracking performance, experiment", similar, "error_m", ERROR, UM)
    f["15"] = figures.time_series(file("fig15-exp-control-input-similar"), "Fig. 15: control input under similar "
                                  "tracking performance, experiment", similar, "force_cmd_N", INPUT)
    plants = {"nominal plant": sim["asmcu"], **{labels.plant(v): r.variants[v, "asmcu"][1] for v in VARIANTS}}
    f["16"] = figures.time_series(file("fig16-parameter-change"), "Fig. 16: ASMCU tracking error, plant Je and Be "
                                  "changed by ±10 %, simulation", plants, "error_m", ERROR, UM)
    f["17"] = figures.time_series(file("fig17-high-speed"), "Fig. 17: tracking error at 200 mm/s, simulation",
                                  {labels.controller(c): r.fast[c][1] for c in ("asmc", "asmcu")}, "error_m", ERROR, UM)
    for sc in CIRCLE_SCENARIOS:
        worst = max(abs(r.circle[sc, c][0]["contour"]["max_abs_radial_error_m"]) for c in SIM_CONTROLLERS)
        mag = 10 ** math.floor(math.log10(0.15 * CIRCLE_RADIUS_M / worst)) if worst > 0 else 1.0
        f[f"circle-{sc}"] = figures.circle(
            file(f"contour-circle-{sc}"), f"Contouring test, {sc}: {CIRCLE_RADIUS_M * 1e3:g} mm circle at "
            f"{CIRCLE_FEED_M_S * 1e3:g} mm/s", {labels.controller(c): r.circle[sc, c][1] for c in SIM_CONTROLLERS},
            CIRCLE_CENTRE_M, CIRCLE_RADIUS_M, mag)
    return f


def _img(path: Path, out_dir: Path, alt: str) -> str:
    return f"![{alt}]({path.relative_to(out_dir).as_posix()})"
