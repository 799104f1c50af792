"""The reproduction's report: its figures, and its prose (the Markdown templates in
twin/paper/templates/) with the numbers and tables of the analysis (twin.paper.analysis) filled in."""

from __future__ import annotations

import math
from pathlib import Path
from string import Template

from twin.paper import figures
from twin.paper.analysis import (
    Results,
    calibrated_fields,
    circle_table,
    machine_fields,
    results_fields,
    what_changed_fields,
)
from twin.paper.jobs import CIRCLE_SCENARIOS
from twin.paper.numbers import SIM_CONTROLLERS, UM, energy
from twin.plant.feed_drive import AXES
from twin.plant.model_files import VARIANTS
from twin.reference.trajectory import CIRCLE_CENTRE_M, CIRCLE_FEED_M_S, CIRCLE_RADIUS_M

TEMPLATES = Path(__file__).resolve().parent / "templates"
"""The report's prose: results.md and its parts; ``${name}`` is a field of the analysis."""


def render(template: str, fields: dict[str, str]) -> str:
    """``templates/<template>.md`` with its fields filled in (a field missing from ``fields`` raises KeyError)."""
    return Template((TEMPLATES / f"{template}.md").read_text()).substitute(fields)


def results_text(r: Results, figs: dict[str, Path], out_dir: Path, command: str, wall_s: float, seeds: int) -> str:
    """The text of results.md."""
    circles = [render("circle_scenario", {
        "scenario": sc, "circle_table": "\n".join(circle_table(r, sc)),
        "circle_image": f"![circle, {sc}]({_relative(figs[f'circle-{sc}'], out_dir)})"}) for sc in CIRCLE_SCENARIOS]
    calibrated = render("calibrated", calibrated_fields(r, seeds)) if r.calibrated else render("calibrated_missing", {})
    return render("results", {**results_fields(r, figs, out_dir, command, wall_s, seeds),
                              "what_changed": render("what_changed", what_changed_fields(r)),
                              "circle_sections": "\n".join(circles), "calibrated": calibrated,
                              "machine": render("machine", machine_fields(r, seeds))})


def _relative(path: Path, out_dir: Path) -> str:
    return path.relative_to(out_dir).as_posix()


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
