"""The runs of the reproduction (``python -m twin.reproduce``): which runs, how each one runs, and
the pool that runs them; each run's metrics JSON and the series the figures draw."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from control import DEFAULT_PARAMS_FILE
from twin.errors import SimulationError
from twin.paper.numbers import EXPERIMENT_CONTROLLERS, SIM_CONTROLLERS
from twin.plant.feed_drive import AXES
from twin.plant.model_files import MACHINE_MODEL, VARIANTS, variant_path
from twin.reference.contour import path_distance_m, radial_error_m
from twin.reference.trajectory import CIRCLE_CENTRE_M, CIRCLE_FEED_M_S, CIRCLE_RADIUS_M, CIRCLE_RAMP_S, get_trajectory
from twin.sim.cluster import Cluster
from twin.sim.parallel import map_processes
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, compile_ahead, prepare, run

CALIBRATED = {
    scenario: DEFAULT_PARAMS_FILE.parent / "calibrated" / f"table{n}_asmc.toml"
    for scenario, n in (("paper-sim", 4), ("paper-experiment", 5))
}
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
    if not window.any():  # a shortened run ends inside the ramp: take what it has
        window = np.ones_like(t, dtype=bool)
    trajectory = get_trajectory(trajectory_name)
    path_t = np.linspace(
        0.0, trajectory.duration_s, math.ceil(trajectory.duration_s * CIRCLE_FEED_M_S / PATH_SPACING_M) + 1
    )
    path = np.array(trajectory.sample(path_t)[0]).T
    radial = radial_error_m(points[window], CIRCLE_CENTRE_M, CIRCLE_RADIUS_M)
    contour = path_distance_m(path, points[window])
    tracking = np.hypot(sink["x1/table_error_m"], sink["x2/table_error_m"])[window]
    angle = np.arctan2(points[window, 1] - CIRCLE_CENTRE_M[1], points[window, 0] - CIRCLE_CENTRE_M[0])
    metrics = {
        "max_abs_radial_error_m": float(np.abs(radial).max()),
        "circular_deviation_m": float(radial.max() - radial.min()),
        "mean_contour_error_m": float(contour.mean()),
        "max_contour_error_m": float(contour.max()),
        "max_tracking_error_m": float(tracking.max()),
        "evaluated_s": float(window.sum() * (t[1] - t[0])),
    }
    series = {"contour/angle_rad": angle[::SERIES_STEP], "contour/radial_error_m": radial[::SERIES_STEP]}
    return metrics, series


def run_job(job: Job) -> tuple[dict, dict[str, np.ndarray]]:
    """Run ``job`` (in a worker process): its metrics JSON and its decimated series."""
    sink = MemorySink()
    outcome = run(prepare(job.config), [sink])
    outcome.raise_if_interrupted()
    if outcome.status not in ("ok", "saturated"):       # a saturated run ran to its end: the report says so
        raise SimulationError(f"{' '.join(map(str, job.key))}: {outcome.message}")
    report = outcome.to_json()  # the paper's tables read the metrics JSON, as a user's would
    series: dict[str, np.ndarray] = {}
    if job.config.trajectory == "circle":
        report["contour"], series = circle_metrics(sink)
    if job.keep_series:
        names = ["time_s", *(f"{a}/{c}" for a in AXES for c in SERIES_COLUMNS)]
        series |= {n: sink[n][::SERIES_STEP] for n in names if n in sink.index}
    return report, series


def run_jobs(jobs: Sequence[Job], processes: int, progress: bool = True,
             dask: str | None = None) -> dict[tuple, tuple[dict, dict]]:
    """Run every job, on ``processes`` worker processes (1: in this process) or, with ``dask`` (an address
    of twin.sim.cluster: ``local:N``, ``tcp://host:8786``), on a Dask cluster; results by key."""
    with tqdm(total=len(jobs), desc="runs", unit="run", disable=not progress, file=sys.stderr) as bar:
        if dask is not None:
            with Cluster(dask) as cluster:
                outcomes = cluster.map(run_job, jobs, bar.update)
        else:
            if processes > 1:
                compile_ahead([job.config for job in jobs])
            outcomes = map_processes(run_job, jobs, processes, bar.update)
    return {job.key: result for job, result in zip(jobs, outcomes)}


def build_jobs(duration_s: float | None, seeds: int) -> list[Job]:
    """Every run of the reproduction."""
    d = duration_s
    jobs = [Job(("table4", c), RunConfig(controller=c, duration_s=d), keep_series=True) for c in SIM_CONTROLLERS]
    jobs += [
        Job(
            ("table5", c, s),
            RunConfig(controller=c, scenario="paper-experiment", seed=s, duration_s=d),
            keep_series=s == 0,
        )
        for c in EXPERIMENT_CONTROLLERS
        for s in range(seeds)
    ]
    jobs += [
        Job(("fig16", v, c), RunConfig(controller=c, model=variant_path(v), duration_s=d), keep_series=True)
        for v in VARIANTS
        for c in FIG16_CONTROLLERS
    ]
    jobs += [
        Job(("fig17", c), RunConfig(controller=c, trajectory="high-speed", duration_s=d), keep_series=True)
        for c in FIG17_CONTROLLERS
    ]
    jobs += [
        Job(
            ("circle", sc, c),
            RunConfig(controller=c, scenario=sc, trajectory="circle", duration_s=d),
            keep_series=c == "asmcu" and sc == "paper-sim",
        )
        for sc in CIRCLE_SCENARIOS
        for c in SIM_CONTROLLERS
    ]
    if all(path.is_file() for path in CALIBRATED.values()):
        sim, exp = CALIBRATED["paper-sim"], CALIBRATED["paper-experiment"]
        jobs += [Job(("cal-table4", c), RunConfig(controller=c, params=sim, duration_s=d)) for c in SIM_CONTROLLERS]
        jobs += [
            Job(
                ("cal-table5", c, s),
                RunConfig(controller=c, scenario="paper-experiment", seed=s, params=exp, duration_s=d),
            )
            for c in EXPERIMENT_CONTROLLERS
            for s in range(seeds)
        ]
        jobs += [
            Job(("cal-fig17", c), RunConfig(controller=c, trajectory="high-speed", params=sim, duration_s=d))
            for c in FIG17_CONTROLLERS
        ]
    jobs += [Job(("machine4", c), RunConfig(controller=c, model=MACHINE_MODEL, duration_s=d)) for c in SIM_CONTROLLERS]
    jobs += [
        Job(
            ("machine5", c, s),
            RunConfig(controller=c, model=MACHINE_MODEL, scenario="paper-experiment", seed=s, duration_s=d),
        )
        for c in EXPERIMENT_CONTROLLERS
        for s in range(seeds)
    ]
    return jobs
