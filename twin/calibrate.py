"""Fit the paper's open constants to one of its own rows: ``python -m twin.calibrate TARGETS.toml --out PARAMS.toml``.

The paper leaves the sliding-mode controllers' constants e_max, kbar, xi, eps, varpi and zeta open
(control/params.toml says how the shipped values were chosen). This fits a named set of them to
target metrics of one controller in one scenario, the paper's baseline ASMC, so that the other
controllers' rows become predictions of the same constants (docs/calibration.md). Two target files
ship in ``twin/targets``: ``table4_asmc.toml`` (simulation) and ``table5_asmc.toml`` (experiment).

The objective is ``J = sum over the targets of ln(metric / target)^2``, each metric the mean over
the target file's seeds (trials); it is scale-free and weighs a factor of two alike everywhere.

1. A grid: ``--grid N`` log-spaced values of each fitted constant over its range, every point a
   variant of one batch per seed (twin.sim.batch, the sweep machinery).
2. From the best grid point, Nelder-Mead (scipy.optimize) in the logarithms of the constants,
   within the ranges, its first simplex half a grid step wide, up to ``--max-evaluations`` runs of
   the seeds. The objective is rugged (stick-slip decides the maxima), so the best of every
   evaluation, grid or local, is the result.

The result is a copy of the base parameter file with the fitted values in ``[smc]`` (pass it with
``--params``) and a JSON report beside it (the fit, its residual, every metric against its target).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
import re
import sys
import time
import tomllib
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from control import DEFAULT_PARAMS_FILE
from control.registry import gains_of
from control.smc import SMCConstants
from twin.cli import (
    Parser,
    check_distinct_outputs,
    check_output_path,
    guarded,
    integer,
    write_atomic,
    write_json_atomic,
)
from twin.errors import ParameterError, SimulationError
from twin.plant.factors import CONSTANT_PREFIX
from twin.plant.feed_drive import AXES
from twin.reference.scenarios import SCENARIOS
from twin.sim.batch import run_batch
from twin.sim.cluster import Cluster, add_dask_option
from twin.sim.parallel import worker_pool
from twin.sim.params import load_params
from twin.sim.result import RunReport
from twin.sim.simulation import RunConfig, compile_ahead, prepare, run
from twin.startup import run_command

TARGETS_DIR = Path(__file__).resolve().parent / "targets"
"""The shipped target files: the ASMC rows of Tables 4 and 5."""
AXIS_METRICS = ("max_abs_error_m", "mean_abs_error_m", "rms_error_m", "table_max_abs_error_m",
                "table_mean_abs_error_m", "input_std_N")
"""Per-axis metrics (of the metrics JSON) a target may name."""
MAX_SEEDS = 20


@dataclass(frozen=True)
class Targets:
    """A target file: what to fit, to what, over which ranges.

    Attributes:
        path: the file.
        controller, scenario: the run fitted (a sliding-mode controller).
        seeds: trials averaged (seeds 0 .. seeds-1).
        metrics: (axis, metric) -> target value, SI.
        ranges: constant name -> (lowest, highest) searched, SI.
        duration_s: simulated time (None: the trajectory's).
    """

    path: Path
    controller: str
    scenario: str
    seeds: int
    metrics: dict[tuple[str, str], float]
    ranges: dict[str, tuple[float, float]]
    duration_s: float | None = None


def _positive(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{where} must be a positive number, got {value!r}")
    return float(value)


def load_targets(path: str | Path) -> Targets:
    """Read and check a target file (raises ParameterError with one line)."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the target file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: not a TOML file ({exc})") from None
    unknown = set(doc) - {"controller", "scenario", "seeds", "duration_s", "targets", "fit"}
    if unknown:
        raise ParameterError(f"{path}: unknown key '{sorted(unknown)[0]}' (a target file has controller, scenario, "
                             "seeds, duration_s, [targets.<axis>] and [fit])")
    controller, scenario = doc.get("controller"), doc.get("scenario")
    if not isinstance(controller, str) or not gains_of(controller):
        raise ParameterError(f"{path}: controller must be one of the sliding-mode controllers, got {controller!r}")
    if scenario not in SCENARIOS:
        raise ParameterError(f"{path}: scenario must be one of {', '.join(SCENARIOS)}, got {scenario!r}")
    seeds = doc.get("seeds", 1)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        raise ParameterError(f"{path}: seeds must be an integer from 1 to {MAX_SEEDS}, got {seeds!r}")
    duration = doc.get("duration_s")
    duration = None if duration is None else _positive(duration, f"{path}: duration_s")
    metrics = {}
    for axis, table in (doc.get("targets") or {}).items():
        if axis not in AXES or not isinstance(table, dict):
            raise ParameterError(f"{path}: [targets.{axis}] is not an axis (axes are {', '.join(AXES)})")
        for metric, value in table.items():
            if metric not in AXIS_METRICS:
                raise ParameterError(f"{path}: unknown metric targets.{axis}.{metric} (choose from "
                                     f"{', '.join(AXIS_METRICS)})")
            metrics[axis, metric] = _positive(value, f"{path}: targets.{axis}.{metric}")
    if not metrics:
        raise ParameterError(f"{path}: no [targets.<axis>] metrics to fit")
    names = {f.name for f in dataclasses.fields(SMCConstants)}
    ranges = {}
    for name, bounds in (doc.get("fit") or {}).items():
        if name not in names:
            raise ParameterError(f"{path}: fit.{name} is not an open constant (choose from {', '.join(sorted(names))})")
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise ParameterError(f"{path}: fit.{name} must be a range [lowest, highest], got {bounds!r}")
        lo, hi = (_positive(b, f"{path}: fit.{name}") for b in bounds)
        if not lo < hi:
            raise ParameterError(f"{path}: fit.{name} = [{lo:g}, {hi:g}] is empty")
        ranges[name] = (lo, hi)
    if not ranges:
        raise ParameterError(f"{path}: no [fit] constants to fit")
    if len(metrics) < len(ranges):
        raise ParameterError(f"{path}: {len(ranges)} constants cannot be fitted to {len(metrics)} targets")
    return Targets(path, controller, scenario, seeds, metrics, ranges, duration)


def _run_seed(configs: list[RunConfig]) -> list[RunReport]:
    """One seed's runs (a worker's task): a batch of the variants, or the single run of one."""
    if len(configs) == 1:
        return [run(prepare(configs[0]))]
    return run_batch(configs, nthread=1)


class Objective:
    """J of constant values, each point run on every seed (the seeds in parallel on ``pool``, a point's
    variants batched); remembers every evaluation."""

    def __init__(self, targets: Targets, params: Path, pool: Executor | Cluster):
        self.targets, self.params, self.pool = targets, params, pool
        self.base = load_params(params).smc
        self.evaluations: list[dict] = []

    def factors(self, point: dict[str, float]) -> dict[str, float]:
        return {name: value / getattr(self.base, name) for name, value in point.items()}

    def run_values(self, point: dict[str, float]) -> dict[str, float]:
        """The constants a run of ``point`` uses (base x factor, which may differ from ``point`` in the last
        bit): what the calibrated file writes, so that a run with it repeats the evaluation exactly."""
        return {name: getattr(self.base, name) * f for name, f in self.factors(point).items()}

    def config(self, point: dict[str, float], seed: int) -> RunConfig:
        t = self.targets
        variation = tuple((CONSTANT_PREFIX + name, f) for name, f in self.factors(point).items())
        return RunConfig(controller=t.controller, scenario=t.scenario, seed=seed, duration_s=t.duration_s,
                         params=self.params, variation=variation)

    def __call__(self, points: list[dict[str, float]]) -> list[float]:
        t = self.targets
        runs = list(self.pool.map(_run_seed, [[self.config(p, seed) for p in points] for seed in range(t.seeds)]))
        values = []
        for k, point in enumerate(points):
            reports = [runs[seed][k] for seed in range(t.seeds)]
            for report in reports:
                report.raise_if_interrupted()        # run in this process, the run took the signal
            failed = next((report.status for report in reports if not report.ok), None)
            metrics = None if failed else {
                f"{axis}.{metric}": float(np.mean([report.metric(metric, axis) for report in reports]))
                for axis, metric in t.metrics}
            J = math.inf if metrics is None else sum(
                math.log(metrics[f"{axis}.{metric}"] / target) ** 2 for (axis, metric), target in t.metrics.items())
            self.evaluations.append({"constants": self.run_values(point), "J": J, "metrics": metrics,
                                     "status": failed or "ok"})
            values.append(J)
        return values


def calibrate(targets: Targets, params: Path, grid: int = 5, max_evaluations: int = 40,
              progress=lambda line: None, processes: int = os.cpu_count() or 1, dask: str | None = None) -> dict:
    """Grid, then Nelder-Mead; returns the fit (best constants, J, metrics) and every evaluation.
    The seeds run in parallel on ``processes`` worker processes (kept for the whole search) or, with
    ``dask`` (twin.sim.cluster's ``local:N`` or ``tcp://host:8786``), as tasks of a Dask cluster."""
    if dask is not None:
        with Cluster(dask) as cluster:      # an interrupt cancels the cluster's tasks (Cluster.results)
            return _search(Objective(targets, params, cluster), targets, grid, max_evaluations, progress)
    workers = min(targets.seeds, processes)
    compile_ahead([RunConfig(controller=targets.controller, scenario=targets.scenario, params=params)])
    with worker_pool(workers) as pool:
        try:
            return _search(Objective(targets, params, pool), targets, grid, max_evaluations, progress)
        except KeyboardInterrupt:
            # Nothing of an interrupted search is kept: stop the workers now (they ignore SIGINT and
            # SIGTERM, and one blocked on sending a result the parent no longer reads would hang the exit).
            for worker in list(getattr(pool, "_processes", {}).values()):
                worker.kill()
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _search(objective: Objective, targets: Targets, grid: int, max_evaluations: int, progress) -> dict:
    names = list(targets.ranges)
    logs = {n: np.linspace(math.log(lo), math.log(hi), grid) for n, (lo, hi) in targets.ranges.items()}
    points = [dict(zip(names, (math.exp(v) for v in combo))) for combo in itertools.product(*logs.values())]
    grid_J = objective(points)
    best = int(np.argmin(grid_J))
    progress(f"grid: {len(points)} points x {targets.seeds} seed(s), best J = {grid_J[best]:.4g} at "
             + ", ".join(f"{n} = {points[best][n]:.4g}" for n in names))

    def local(x: np.ndarray) -> float:
        (J,) = objective([{n: float(math.exp(v)) for n, v in zip(names, x)}])
        progress(f"local {len(objective.evaluations) - len(points)}: "
                 + ", ".join(f"{n} = {math.exp(v):.4g}" for n, v in zip(names, x)) + f", J = {J:.4g}")
        return J if math.isfinite(J) else 1e9

    bounds = [(math.log(lo), math.log(hi)) for lo, hi in targets.ranges.values()]
    start = np.log([points[best][n] for n in names])
    step = [(hi - lo) / (grid - 1) / 2.0 for lo, hi in bounds]     # half a grid step: the simplex starts wide
    simplex = [start, *(start + np.eye(len(names))[k] * step[k] * (1 if start[k] + step[k] <= bounds[k][1] else -1)
                        for k in range(len(names)))]
    if max_evaluations > 0:
        minimize(local, start, method="Nelder-Mead", bounds=bounds,
                 options={"maxfev": max_evaluations, "xatol": 0.01, "fatol": 1e-4, "initial_simplex": simplex})
    fit = min(objective.evaluations, key=lambda e: e["J"])
    if not math.isfinite(fit["J"]):
        raise SimulationError(f"{targets.path}: every run of the search diverged; widen or move the ranges")
    return {"fit": fit, "evaluations": objective.evaluations, "grid_points": len(points)}


def calibrated_params_text(base: Path, constants: dict[str, float], header: str) -> str:
    """The base parameter file with the [smc] values of ``constants`` replaced, comments kept."""
    lines = base.read_text(encoding="utf-8").splitlines(keepends=True)
    section, done = None, set()
    for k, line in enumerate(lines):
        heading = re.match(r"\s*\[([^\]]+)\]", line)
        if heading:
            section = heading.group(1).strip()
            continue
        match = re.match(r"(\s*)([A-Za-z_]+)(\s*=\s*)([^#\n]*?)(\s*#.*)?(\n?)$", line)
        if section == "smc" and match and match.group(2) in constants:
            name = match.group(2)
            lines[k] = (f"{match.group(1)}{name}{match.group(3)}{constants[name]!r}"
                        f"{match.group(5) or ''}{match.group(6)}")
            done.add(name)
    missing = set(constants) - done
    if missing:
        raise ParameterError(f"{base}: no [smc] line for {', '.join(sorted(missing))} to replace")
    return header + "".join(lines)


def _shown(path: Path) -> str:
    """A path as the report records it: relative to the working directory when inside it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.calibrate",
               description="Fit the sliding-mode controllers' open constants to a row of the paper and write "
                           "a parameter file.")
    p.add_argument("targets", type=Path, metavar="TARGETS.toml",
                   help=f"what to fit (shipped: {', '.join(sorted(f.name for f in TARGETS_DIR.glob('*.toml')))} "
                        f"in {TARGETS_DIR})")
    p.add_argument("--out", type=Path, required=True, metavar="PARAMS.toml",
                   help="the calibrated parameter file (pass it with --params); its report is PARAMS.json beside it")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="the base parameter file (default: the shipped control/params.toml)")
    p.add_argument("--grid", type=integer(2, 12), default=5, help="grid values per constant (default: %(default)s)")
    p.add_argument("--max-evaluations", type=integer(0, 1000), default=40,
                   help="Nelder-Mead evaluations after the grid (default: %(default)s)")
    add_dask_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return guarded(parser.prog, lambda: _calibrate_and_write(args), "; nothing written")


def _calibrate_and_write(args: argparse.Namespace) -> int:
    base = args.params or DEFAULT_PARAMS_FILE
    report_path = args.out.with_suffix(".json")
    started = time.perf_counter()
    check_distinct_outputs({"--out": args.out, "--out (report)": report_path},
                           {"TARGETS.toml": args.targets, "--params": base})
    for path in (args.out, report_path):
        check_output_path(path)
    targets = load_targets(args.targets)
    base_constants = load_params(base).smc
    result = calibrate(targets, base, args.grid, args.max_evaluations,
                       progress=(lambda line: None) if args.quiet else (lambda line: print(line, file=sys.stderr)),
                       dask=args.dask)
    fit = result["fit"]
    fitted = ", ".join(f"{n} = {v:.6g} (was {getattr(base_constants, n):.6g})" for n, v in fit["constants"].items())
    header = (f"# Calibrated by `python -m twin.calibrate {args.targets.name}`: {fitted}"
              f",\n# fitted to {targets.controller} in {targets.scenario} ({targets.seeds} seed(s)), "
              f"J = {fit['J']:.4g}. Everything else as {base.name}.\n\n")
    write_atomic(args.out, calibrated_params_text(base, fit["constants"], header))
    load_params(args.out)                                   # it loads as a parameter file
    report = {"targets": {"path": _shown(targets.path), "controller": targets.controller,
                          "scenario": targets.scenario, "seeds": targets.seeds,
                          "metrics": {f"{a}.{m}": v for (a, m), v in targets.metrics.items()},
                          "ranges": {n: list(r) for n, r in targets.ranges.items()}},
              "base_params": _shown(base), "calibrated_params": _shown(args.out),
              "base_constants": {n: getattr(base_constants, n) for n in targets.ranges},
              "fitted_constants": fit["constants"], "J": fit["J"], "metrics": fit["metrics"],
              "ratio_to_target": {k: v / targets.metrics[tuple(k.split("."))] for k, v in fit["metrics"].items()},
              "grid_points": result["grid_points"], "evaluations": result["evaluations"],
              "wall_time_s": time.perf_counter() - started}
    write_json_atomic(report_path, report)
    print(", ".join(f"{n} = {v:.6g}" for n, v in fit["constants"].items()) + f"; J = {fit['J']:.4g} after "
          f"{len(result['evaluations'])} evaluations ({time.perf_counter() - started:.0f} s)")
    for key, value in fit["metrics"].items():
        scale, unit = (1e6, " um") if key.endswith("_m") else (1.0, "")
        print(f"  {key:<28} {value * scale:>10.4g}   target {targets.metrics[tuple(key.split('.'))] * scale:.4g}{unit}")
    print(f"wrote {args.out} and {report_path}")
    return 0

if __name__ == "__main__":
    run_command(main)
