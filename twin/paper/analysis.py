"""The reproduction's analysis: the results grouped as the report uses them, the claims and their
verdicts, the tables, and every number of the report's prose, as the fields of its templates
(twin/paper/templates/*.md, filled in by twin.paper.report)."""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Callable, Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from control import DEFAULT_PARAMS_FILE
from twin.paper.jobs import CALIBRATED, CIRCLE_SCENARIOS, FIG16_CONTROLLERS, FIG17_CONTROLLERS, build_jobs
from twin.paper.markdown import markdown_table, provenance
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
from twin.plant.feed_drive import AXES
from twin.plant.model_files import VARIANTS, variant_path
from twin.reference.trajectory import CIRCLE_CENTRE_M, CIRCLE_FEED_M_S, CIRCLE_RADIUS_M, CIRCLE_RAMP_S
from twin.sim.result import SATURATED_FRACTION_LIMIT

PAPER_CLAIMS = {
    "mean": ("abstract, conclusion", "the average tracking error could be reduced by 33.33 %", -0.3333),
    "max": ("abstract, conclusion", "the maximum tracking error by about 64 % on average", -0.64),
    "energy": ("abstract, conclusion", "the energy consumption could be reduced by 2 % on average under similar "
               "tracking performance", -0.02),
}
"""The abstract's and conclusion's claims: where, their wording, the stated relative change."""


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
        self.saturated = [" ".join(map(str, key)) for key, (report, _) in out.items()
                          if report["status"] == "saturated"]
        """The runs whose current was at the drive's limit too often (twin.sim.result.SATURATED_FRACTION_LIMIT)."""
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
    head = ["plant", "Je, Be", *(f"{c.upper()} mean x1, x2 [µm]" for c in FIG16_CONTROLLERS),
            *(f"{c.upper()} max x1, x2 [µm]" for c in FIG16_CONTROLLERS)]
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
    return markdown_table(["metric", "axis", "ASMC [µm]", "ASMCU [µm]", "SMCU [µm]", "ASMCU vs ASMC, twin",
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
    return markdown_table(["controller", "max abs radial error [µm]", "circular deviation [µm]",
                           "mean contour error [µm]", "max contour error [µm]", "max tracking error (vector) [µm]",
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
    """Each axis's max |e| [µm], the mean over the trials."""
    return ", ".join(f"{np.mean([t['axes'][a]['max_abs_error_m'] for t in trials]) * UM:.2f}" for a in AXES)


PREVIOUS_TABLE4_UM = {"asmc": (1.121, 1.284, 0.731, 0.721), "asmcu": (1.067, 0.580, 0.075, 0.142)}
"""The previous version's paper-sim results (max x1, max x2, mean x1, mean x2 [µm]), before the exact stick:
history, quoted to say what changed."""


def true_error_table(reports: dict[str, dict]) -> list[str]:
    """Measured (encoder) against true (table) errors per controller and axis [µm]."""
    rows = [[c, *(f"{reports[c]['axes'][a][k] * UM:.3f}" for a in AXES
                  for k in ("max_abs_error_m", "table_max_abs_error_m", "mean_abs_error_m", "table_mean_abs_error_m"))]
            for c in reports]
    head = ["controller", *(f"{a} {what}" for a in AXES for what in ("max", "true max", "mean", "true mean"))]
    return markdown_table(head, rows)



def results_fields(
    r: Results, figs: dict[str, Path], out_dir: Path, command: str, wall_s: float, seeds: int
) -> dict[str, str]:
    """The fields of templates/results.md (the circle sections, the calibrated and machine parts apart)."""
    sim, t = r.sim, r.trials
    s0 = sim["asmcu"]

    def img(key, alt):
        return f"![{alt}]({figs[key].relative_to(out_dir).as_posix()})"

    def trial_mean(name, getter):
        return mean_over(t[name], getter)

    def per_axis(value, fmt):
        return ", ".join(format(value(a), fmt) for a in AXES)

    u = r.exp_series["asmcu"]

    def z_peak(axis):
        return float(np.abs(u[f"{axis}/ctrl/z_m"]).max())

    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    return {
        "provenance_command": provenance(command),
        "computer": format(_machine(), ""),
        "saturated_note": (
            f"\n\nRuns with the status `saturated` (the current at the drive's limit in more than "
            f"{SATURATED_FRACTION_LIMIT * 100:g} % of the periods: a loop that lost its authority; their numbers "
            f"are reported, not trusted): {', '.join(f'`{k}`' for k in r.saturated)}."
            if r.saturated else ""
        ),
        "wall": format(wall_s, ".0f"),
        "len_build_jobs_none_seeds": format(len(build_jobs(None, seeds)), ""),
        "claims_table": "\n".join(claims_table(r)),
        "per_axis_spread_tr_max_abs_error_time_tr_t_asmc": format(
            per_axis(lambda a: spread([tr["axes"][a]["max_abs_error_time_s"] for tr in t["asmc"]]), "s"), ""
        ),
        "per_axis_spread_tr_max_abs_error_time_tr_t_asmcu": format(
            per_axis(lambda a: spread([tr["axes"][a]["max_abs_error_time_s"] for tr in t["asmcu"]]), "s"), ""
        ),
        "trial_mean_asmcu_max_sum_trial_mean_asmc_max_sum": format(
            trial_mean("asmcu", max_sum) / trial_mean("asmc", max_sum), ".2f"
        ),
        "trial_mean_asmcig_max_sum_trial_mean_asmc_max_su": format(
            trial_mean("asmcig", max_sum) / trial_mean("asmc", max_sum), ".2f"
        ),
        "trial_mean_asmcu_mean_sum_trial_mean_asmcig_mean": format(
            trial_mean("asmcu", mean_sum) / trial_mean("asmcig", mean_sum), ".2f"
        ),
        "trial_mean_asmcu_max_sum_trial_mean_asmcig_max_s": format(
            trial_mean("asmcu", max_sum) / trial_mean("asmcig", max_sum), ".2f"
        ),
        "mean_sum_sim_asmcu_mean_sum_sim_smcu": format(mean_sum(sim["asmcu"]) / mean_sum(sim["smcu"]), ".2f"),
        "max_sum_sim_asmcu_max_sum_sim_smcu": format(max_sum(sim["asmcu"]) / max_sum(sim["smcu"]), ".2f"),
        "s0_trajectory": format(s0["trajectory"], ""),
        "s0_simulated": format(s0["simulated_s"], ".2f"),
        "s0_disturbance_n": format(s0["disturbance_N"], ""),
        "table4_sim": "\n".join(table4(sim)),
        "ratios_sim": "\n".join(ratios(sim)),
        "mean_sum_sim_asmcu_mean_sum_sim_asmc": format(mean_sum(sim["asmcu"]) / mean_sum(sim["asmc"]), ".2f"),
        "sum_paper_table4_asmcu_mean_sum_paper_table4_asm": format(
            sum(PAPER_TABLE4["asmcu"]["mean"]) / sum(PAPER_TABLE4["asmc"]["mean"]), ".2f"
        ),
        "lower_mean_sum_sim_asmcu_mean_sum_sim_smcu": format(_lower(mean_sum(sim["asmcu"]), mean_sum(sim["smcu"])), ""),
        "mean_sum_sim_asmcu_um": format(mean_sum(sim["asmcu"]) * UM, ".3f"),
        "mean_sum_sim_smcu_um": format(mean_sum(sim["smcu"]) * UM, ".3f"),
        "max_time_sim_asmc": format(_max_time(sim["asmc"]), ""),
        "max_time_sim_asmcu": format(_max_time(sim["asmcu"]), ""),
        "energy_sim_asmcu_energy_sim_asmc": format(energy(sim["asmcu"]) / energy(sim["asmc"]), ".4f"),
        "paper_table4_asmcu_energy_j_paper_table4_asmc_en": format(
            PAPER_TABLE4["asmcu"]["energy_J"] / PAPER_TABLE4["asmc"]["energy_J"], ".4f"
        ),
        "sim_asmc_energy_motion_j": format(sim["asmc"]["energy_motion_J"], ".1f"),
        "seeds": format(seeds, ""),
        "seeds_1": format(seeds - 1, ""),
        "table5_t": "\n".join(table5(t)),
        "table5_ratios_t": "\n".join(table5_ratios(t)),
        "spread_tr_x2_max_abs_error_m_tr_t_asmc_um": format(
            spread([tr["axes"]["x2"]["max_abs_error_m"] for tr in t["asmc"]], UM), ""
        ),
        "trial_mean_asmcu_mean_sum_trial_mean_asmc_mean_s": format(
            trial_mean("asmcu", mean_sum) / trial_mean("asmc", mean_sum), ".2f"
        ),
        "trial_mean_asmcig_std_u_trial_mean_asmc_std_u": format(
            trial_mean("asmcig", std_u) / trial_mean("asmc", std_u), ".3f"
        ),
        "paper_table5_asmcig_std_u_n_paper_table5_asmc_st": format(
            PAPER_TABLE5["asmcig"]["std_u_N"] / PAPER_TABLE5["asmc"]["std_u_N"], ".3f"
        ),
        "img_3_fig_3": img("3", "Fig. 3"),
        "img_4_fig_4": img("4", "Fig. 4"),
        "mean_sum_sim_asmc_mean_sum_sim_asmcu": format(mean_sum(sim["asmc"]) / mean_sum(sim["asmcu"]), ".1f"),
        "per_axis_sim_asmcu_input_std_n_sim_asmc_input_st": format(
            per_axis(lambda a: sim["asmcu"]["axes"][a]["input_std_N"] / sim["asmc"]["axes"][a]["input_std_N"], ".4f"),
            "",
        ),
        "img_6_fig_6": img("6", "Fig. 6"),
        "img_7_fig_7": img("7", "Fig. 7"),
        "img_8_fig_8": img("8", "Fig. 8"),
        "img_9_fig_9": img("9", "Fig. 9"),
        "img_10_fig_10": img("10", "Fig. 10"),
        "per_axis_z_peak_1000_0_2": format(per_axis(lambda a: z_peak(a) * 1000.0, ".2f"), ""),
        "per_axis_u_ctrl_z_m_1_1000_0_2": format(per_axis(lambda a: u[f"{a}/ctrl/z_m"][-1] * 1000.0, ".2f"), ""),
        "z_returns": "it returns close to zero (below a tenth of its peak) on both axes"
        if all(abs(u[f"{a}/ctrl/z_m"][-1]) < 0.1 * z_peak(a) for a in AXES)
        else "it has not returned to zero by the end of the run, unlike the paper's",
        "per_axis_u_ctrl_mu_m_s2_1_3_g": format(per_axis(lambda a: u[f"{a}/ctrl/mu_m_s2"][-1], ".3g"), ""),
        "img_11_fig_11": img("11", "Fig. 11"),
        "img_12_fig_12": img("12", "Fig. 12"),
        "img_12_b_k_hat": img("12b", "k_hat"),
        "sum_energy_g_max_energy_energy_u_g_u_zip_t_asmci": format(
            sum((energy(g) > max(energy(a), energy(u)) for g, a, u in zip(t["asmcig"], t["asmc"], t["asmcu"]))), ""
        ),
        "pct_change_t_asmcu_t_asmcig_energy": format(_pct(change(t["asmcu"], t["asmcig"], energy)), ""),
        "pct_paper_table5_asmcu_energy_j_paper_table5_asm": format(
            _pct(PAPER_TABLE5["asmcu"]["energy_J"] / PAPER_TABLE5["asmcig"]["energy_J"] - 1), ""
        ),
        "img_13_fig_13": img("13", "Fig. 13"),
        "trial_mean_asmcig_std_u": format(trial_mean("asmcig", std_u), ".2f"),
        "trial_mean_asmc_std_u": format(trial_mean("asmc", std_u), ".2f"),
        "trial_mean_asmcu_std_u": format(trial_mean("asmcu", std_u), ".2f"),
        "img_14_fig_14": img("14", "Fig. 14"),
        "img_15_fig_15": img("15", "Fig. 15"),
        "max_mean_sum_variants_v_asmcu_0_v_variants_mean": format(
            max(mean_sum(r.variants[v, "asmcu"][0]) for v in VARIANTS) / mean_sum(sim["asmcu"]), ".2f"
        ),
        "max_mean_sum_variants_v_asmcu_0_v_variants_mean_2": format(
            max(mean_sum(r.variants[v, "asmcu"][0]) for v in VARIANTS) / mean_sum(sim["asmc"]), ".2f"
        ),
        "fig16_table": "\n".join(fig16_table(r)),
        "img_16_fig_16": img("16", "Fig. 16"),
        "fig17_table": "\n".join(fig17_table(r)),
        "img_17_fig_17": img("17", "Fig. 17"),
        "circle_radius_m_1000_0": format(CIRCLE_RADIUS_M * 1000.0, "g"),
        "circle_feed_m_1000_0": format(CIRCLE_FEED_M_S * 1000.0, "g"),
        "circle_feed_m_60": format(CIRCLE_FEED_M_S * 60, "g"),
        "circle_centre_m_0_1000_0": format(CIRCLE_CENTRE_M[0] * 1000.0, "g"),
        "circle_centre_m_1_1000_0": format(CIRCLE_CENTRE_M[1] * 1000.0, "g"),
        "circle_ramp": format(CIRCLE_RAMP_S, "g"),
        "circle_feed_m_2_circle_radius_m": format(CIRCLE_FEED_M_S**2 / CIRCLE_RADIUS_M, ".2f"),
    }


def calibrated_fields(r: Results, seeds: int) -> dict[str, str]:
    """The fields of templates/calibrated.md (``r.calibrated`` is not None)."""
    cal = r.calibrated
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    t, d = cal.trials, r.trials
    return {
        "calibration_paper_sim": format(_calibration("paper-sim"), ""),
        "calibration_paper_experiment": format(_calibration("paper-experiment"), ""),
        "table4_cal_sim": "\n".join(table4(cal.sim)),
        "ratios_cal_sim": "\n".join(ratios(cal.sim)),
        "seeds": format(seeds, ""),
        "table5_t": "\n".join(table5(t)),
        "table5_ratios_t": "\n".join(table5_ratios(t)),
        "claims_table_cal": "\n".join(claims_table(cal)),
        "mean_sum_t_asmcu_0_mean_sum_t_asmc_0": format(mean_sum(t["asmcu"][0]) / mean_sum(t["asmc"][0]), ".2f"),
        "mean_sum_d_asmcu_0_mean_sum_d_asmc_0": format(mean_sum(d["asmcu"][0]) / mean_sum(d["asmc"][0]), ".2f"),
        "paper_sum_paper_table5_asmcu_mean_paper_sum_pape": format(
            _paper_sum(PAPER_TABLE5, "asmcu", "mean") / _paper_sum(PAPER_TABLE5, "asmc", "mean"), ".2f"
        ),
        "max_sum_t_asmcu_0_max_sum_t_asmc_0": format(max_sum(t["asmcu"][0]) / max_sum(t["asmc"][0]), ".2f"),
        "max_sum_d_asmcu_0_max_sum_d_asmc_0": format(max_sum(d["asmcu"][0]) / max_sum(d["asmc"][0]), ".2f"),
        "paper_sum_paper_table5_asmcu_max_paper_sum_paper": format(
            _paper_sum(PAPER_TABLE5, "asmcu", "max") / _paper_sum(PAPER_TABLE5, "asmc", "max"), ".2f"
        ),
        "per_axis_max_t_asmcig": format(per_axis_max(t["asmcig"]), ""),
        "join_v_1000_0_g_v_paper_table5_asmcig_max": format(
            ", ".join(f"{v * 1000.0:g}" for v in PAPER_TABLE5["asmcig"]["max"]), ""
        ),
        "per_axis_max_t_asmcu": format(per_axis_max(t["asmcu"]), ""),
        "join_v_1000_0_g_v_paper_table5_asmcu_max": format(
            ", ".join(f"{v * 1000.0:g}" for v in PAPER_TABLE5["asmcu"]["max"]), ""
        ),
    }


def what_changed_fields(r: Results) -> dict[str, str]:
    """The fields of templates/what_changed.md."""

    def now(c):
        a = r.sim[c]["axes"]
        return tuple(a[x][k] * UM for k in ("max_abs_error_m", "mean_abs_error_m") for x in AXES)

    def cells(values):
        return f"max {values[0]:.3f} / {values[1]:.3f}, mean {values[2]:.3f} / {values[3]:.3f} µm"

    return {
        "cells_previous_table4_um_asmc": format(cells(PREVIOUS_TABLE4_UM["asmc"]), ""),
        "cells_now_asmc": format(cells(now("asmc")), ""),
        "cells_previous_table4_um_asmcu": format(cells(PREVIOUS_TABLE4_UM["asmcu"]), ""),
        "cells_now_asmcu": format(cells(now("asmcu")), ""),
    }


def machine_fields(r: Results, seeds: int) -> dict[str, str]:
    """The fields of templates/machine.md."""
    ms, mt = r.machine_sim, r.machine_trials
    mean_sum, max_sum = error("mean_abs_error_m"), error("max_abs_error_m")
    return {
        "table4_ms": "\n".join(table4(ms)),
        "ratios_ms": "\n".join(ratios(ms)),
        "true_error_table_ms": "\n".join(true_error_table(ms)),
        "mean_sum_ms_asmcu_mean_sum_ms_asmc": format(mean_sum(ms["asmcu"]) / mean_sum(ms["asmc"]), ".2f"),
        "mean_sum_sim_asmcu_mean_sum_sim_asmc": format(mean_sum(r.sim["asmcu"]) / mean_sum(r.sim["asmc"]), ".2f"),
        "max_sum_ms_asmcu_max_sum_ms_asmc": format(max_sum(ms["asmcu"]) / max_sum(ms["asmc"]), ".2f"),
        "max_sum_sim_asmcu_max_sum_sim_asmc": format(max_sum(r.sim["asmcu"]) / max_sum(r.sim["asmc"]), ".2f"),
        "seeds": format(seeds, ""),
        "table5_mt": "\n".join(table5(mt)),
        "table5_ratios_mt": "\n".join(table5_ratios(mt)),
    }
