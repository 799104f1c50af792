"""Sweep plant and gain variations: ``python -m twin.sweep --vary mass=0.8:1.2:5 --vary friction=0.5:1.5:5``.

Runs every variant of a grid (``NAME=LO:HI:N``, or a list ``NAME=V1,V2,...``) or of a Monte-Carlo
sample (``--samples N`` with ``NAME=LO:HI`` ranges, drawn uniformly with ``--seed``) for one or
more controllers, stepping the variants together (twin.sim.batch: MuJoCo's batch on all cores, the
controllers on arrays). Plant factors scale the MJCF's values (mass, friction, damping); ``gain.*``
factors scale the sliding-mode gains; ``disturbance_N`` sets the disturbance. Writes a CSV of the
metrics per controller and variant (SI units) and a plot of one metric over the variations (a
heat map for a two-factor grid). Every user error ends with one line on stderr and exit status 2;
an output that fails after the sweep, with exit status 1.
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

from control import CONTROLLERS
from control.smc import SMCConstants, SMCGains
from twin.cli import (
    EXIT_RUN_FAILED,
    EXIT_SIGNAL,
    EXIT_USAGE,
    Parser,
    add_condition_arguments,
    check_distinct_outputs,
    check_output_path,
    command_signals,
    condition_fields,
    condition_inputs,
    integer,
    write_atomic,
)
from twin.errors import ParameterError, TwinError
from twin.paper.labels import FORMATS, figure_format
from twin.paper.sweep_figure import sweep_figure
from twin.plant.factors import check_values, gain_names, variation_names
from twin.plant.feed_drive import AXES
from twin.sim.batch import run_batch
from twin.sim.result import RunReport
from twin.sim.simulation import RunConfig

AXIS_METRICS = ("max_abs_error_m", "mean_abs_error_m", "rms_error_m", "table_max_abs_error_m",
                "table_mean_abs_error_m", "input_std_N", "max_abs_current_A")
"""Per-axis metrics of the CSV (``x1_max_abs_error_m``, ...)."""
TOTAL_METRICS = ("energy_electrical_J", "energy_no_regen_J", "energy_motion_J")
"""Whole-run metrics of the CSV."""
MAX_VARIANTS = 100_000
"""Most variants a sweep runs (beyond it a grid is a typo: 10 factors of 10 values)."""


def variation_spec(text: str) -> tuple[str, list[float] | tuple[float, float]]:
    """argparse type of ``--vary``: ``NAME=LO:HI:N`` (grid), ``NAME=V1,V2,...`` (list) or ``NAME=LO:HI``
    (range, for --samples)."""
    name, sep, spec = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME=LO:HI:N, NAME=V1,V2,... or NAME=LO:HI")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) == 2:
                lo, hi = float(parts[0]), float(parts[1])
                if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                    raise ValueError
                return name, (lo, hi)
            if len(parts) != 3:
                raise ValueError
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
            if not (math.isfinite(lo) and math.isfinite(hi) and 1 <= n <= MAX_VARIANTS):
                raise ValueError
            return name, np.linspace(lo, hi, n).tolist()
        values = [float(v) for v in spec.split(",")]
        if not all(math.isfinite(v) for v in values):
            raise ValueError
        return name, values
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"'{text}': the values must be LO:HI:N (finite numbers, N from 1 to {MAX_VARIANTS}), "
            "V1,V2,... or LO:HI with LO <= HI") from None


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.sweep", description=__doc__.split("\n\n")[0])
    names = variation_names(gain_names(SMCGains), gain_names(SMCConstants))
    p.add_argument("--vary", type=variation_spec, action="append", required=True, metavar="NAME=VALUES",
                   help=f"a variation and its values (repeat for more): {', '.join(names)}; "
                        "factors on the MJCF's or the preset's values, disturbance_N in N")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="Monte Carlo: N variants drawn uniformly from the --vary ranges (LO:HI) with --seed, "
                        "instead of the grid of all combinations")
    p.add_argument("--controller", nargs="+", choices=list(CONTROLLERS), default=["asmcu"],
                   help="control laws to sweep (default: asmcu)")
    add_condition_arguments(p)
    p.add_argument("--threads", type=integer(0), default=0, metavar="N",
                   help="threads stepping the physics (default: 0, all cores)")
    p.add_argument("--batch-size", type=integer(1), default=256, metavar="N",
                   help="most variants simulated at once (default: %(default)s)")
    p.add_argument("--out", type=Path, default=Path("sweep.csv"), metavar="FILE.csv",
                   help="metrics per controller and variant (default: %(default)s)")
    p.add_argument("--plot", type=Path, default=None, metavar="FILE",
                   help="plot of --metric over the variations (default: the CSV's name with the --format suffix)")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="the plot's file format: png (150 dpi), svg or pdf (vector) "
                        "(default: --plot's suffix if it is one of them, else png)")
    p.add_argument("--metric", choices=[*AXIS_METRICS, *TOTAL_METRICS], default="max_abs_error_m",
                   help="metric of the plot and the summary; per-axis ones are the larger of the axes "
                        "(default: %(default)s)")
    return p


def variations(specs: list[tuple[str, object]], samples: int | None, seed: int) -> list[tuple[tuple[str, float], ...]]:
    """The variants a sweep runs: all combinations of the grid, or ``samples`` Monte-Carlo draws."""
    names = [name for name, _ in specs]
    if len(set(names)) != len(names):
        raise ParameterError(f"a variation is given twice: {', '.join(names)}")
    if samples is None:
        ranges = [name for name, values in specs if isinstance(values, tuple)]
        if ranges:
            raise ParameterError(f"{ranges[0]}: a range LO:HI needs --samples N (or give LO:HI:N for a grid)")
        count = math.prod(len(values) for _, values in specs)
        if count > MAX_VARIANTS:
            raise ParameterError(f"the grid has {count} variants, more than {MAX_VARIANTS}")
        grid = itertools.product(*(values for _, values in specs))
        chosen = [tuple(zip(names, combo)) for combo in grid]
    else:
        if not 1 <= samples <= MAX_VARIANTS:
            raise ParameterError(f"--samples must be 1 to {MAX_VARIANTS}, got {samples}")
        rng = np.random.default_rng(seed)
        columns = []
        for _, values in specs:
            if isinstance(values, tuple):
                columns.append(rng.uniform(values[0], values[1], samples).tolist())
            else:
                columns.append([values[i] for i in rng.integers(0, len(values), samples)])
        chosen = [tuple(zip(names, row)) for row in zip(*columns)]
    for variant in chosen:
        check_values(dict(variant), gain_names(SMCGains), gain_names(SMCConstants))
    return chosen


def csv_text(names: list[str], rows: list[tuple[str, int, tuple, dict]]) -> str:
    """The CSV of a sweep: controller, variant, the variations, status, then the metrics (SI)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["controller", "variant", *names, "status", "simulated_s", *TOTAL_METRICS,
                     *(f"{axis}_{m}" for axis in AXES for m in AXIS_METRICS), "message"])
    for controller, index, variant, report in rows:
        writer.writerow([controller, index, *(repr(v) for _, v in variant), report.status,
                         repr(report.simulated_s), *(repr(report.metric(m)) for m in TOTAL_METRICS),
                         *(repr(report.metric(m, axis)) for axis in AXES for m in AXIS_METRICS),
                         report.message])
    return out.getvalue()


def metric_value(report: RunReport, metric: str) -> float:
    """The plotted metric of a report: the larger of the axes for a per-axis one; NaN if not ok."""
    if not report.ok:
        return math.nan
    if metric in TOTAL_METRICS:
        return report.metric(metric)
    return max(report.metric(metric, axis) for axis in AXES)


def _display(metric: str) -> tuple[str, float]:
    """Label and scale of a metric on the plot (errors in um at the edge)."""
    if metric.endswith("_m"):
        return metric[:-2].replace("_", " ") + " [um]", 1e6
    unit = metric.rsplit("_", 1)[1]
    return metric[: -len(unit) - 1].replace("_", " ") + f" [{unit}]", 1.0


def summary(metric: str, results: dict[str, list[tuple[tuple, dict]]]) -> str:
    label, scale = _display(metric)
    lines = [f"{'controller':<11}{'variants':>9}{'ok':>6}  {label}: best / median / worst, worst variant"]
    for controller, runs in results.items():
        values = np.array([metric_value(r, metric) for _, r in runs])
        ok = np.isfinite(values)
        line = f"{controller:<11}{len(runs):>9}{int(ok.sum()):>6}"
        if ok.any():
            worst = int(np.nanargmax(values))
            where = ", ".join(f"{n}={v:.4g}" for n, v in runs[worst][0])
            line += (f"  {np.nanmin(values) * scale:.4g} / {np.nanmedian(values) * scale:.4g} / "
                     f"{values[worst] * scale:.4g}  ({where})")
        lines.append(line)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    plot = args.plot or args.out.with_suffix(f".{args.format or FORMATS[0]}")
    names = [name for name, _ in args.vary]
    grid = args.samples is None
    restore_signals = command_signals()
    results: dict[str, list[tuple[tuple, dict]]] = {}
    interrupted = None
    failed: list[str] = []
    try:
        fmt = figure_format(plot, args.format)
        check_distinct_outputs({"--out": args.out, "--plot": plot}, condition_inputs(args))
        for path in (args.out, plot):
            check_output_path(path)
        chosen = variations(args.vary, args.samples, args.seed)
        total, started = len(chosen) * len(args.controller), time.perf_counter()
        for n, controller in enumerate(args.controller):
            configs = [RunConfig(controller=controller, variation=v, **condition_fields(args)) for v in chosen]

            def progress(done: int, n=n) -> None:
                finished, elapsed = n * len(chosen) + done, time.perf_counter() - started
                left = f", about {elapsed / finished * (total - finished):.0f} s left" if 0 < finished < total else ""
                print(f"sweep: {finished}/{total} runs ({elapsed:.1f} s{left})", file=sys.stderr, flush=True)
            runs = run_batch(configs, args.threads, args.batch_size, progress=progress)
            results[controller] = list(zip(chosen, runs))
            stopped = [r for r in runs if r.status == "interrupted"]
            if stopped:
                interrupted = stopped[0]
                break
        rows = [(c, i, v, report) for c, runs in results.items() for i, (v, report) in enumerate(runs)]
        values = {c: [(v, metric_value(r, args.metric)) for v, r in runs] for c, runs in results.items()}
        for path, content in ((args.out, lambda: csv_text(names, rows)),
                              (plot, lambda: sweep_figure(names, grid, values, args.metric, fmt))):
            try:
                write_atomic(path, content())
            except OSError as exc:      # checked before the sweep: the sweep stands, its output failed
                failed.append(f"{path}: cannot write ({exc.strerror or exc})")
    except TwinError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:    # a signal outside the loop (while loading): nothing ran
        print(f"{parser.prog}: interrupted by {getattr(exc, 'signal_name', 'SIGINT')} before the sweep",
              file=sys.stderr)
        return EXIT_SIGNAL[getattr(exc, "signal_name", "SIGINT")]
    finally:
        restore_signals()
    print(summary(args.metric, results))
    for error in failed:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
    if failed:
        return EXIT_RUN_FAILED
    print(f"wrote {args.out} and {plot}")
    if interrupted is not None:
        print(f"{parser.prog}: {interrupted.message}; the results so far are written", file=sys.stderr)
        return EXIT_SIGNAL[interrupted.signal or "SIGINT"]
    return 0


if __name__ == "__main__":
    sys.exit(main())
