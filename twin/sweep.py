"""Sweep plant and gain variations: ``python -m twin.sweep --vary inertia=0.8:1.2:5 --vary friction=0.5:1.5:5``.

Runs every variant of a grid (``NAME=LO:HI:N``, or a list ``NAME=V1,V2,...``) or of a Monte-Carlo
sample (``--samples N`` with ``NAME=LO:HI`` ranges, drawn uniformly with ``--seed``) for one or
more controllers, stepping the variants together (twin.sim.batch: each variant's compiled control
period, a group of variants per thread). Plant factors scale the MJCF's values (inertia, carriage
mass, rotor inertia, friction, damping, stiffness: twin.plant.factors); ``gain.*`` factors scale
the sliding-mode gains; ``disturbance_N`` sets the disturbance. Writes a CSV of the
metrics per controller and variant (SI units) and a plot of one metric over the variations (a
heat map for a two-factor grid). The variants run in chunks, here or on a Dask cluster (``--dask``,
docs/scale-out.md); the CSV is written as chunks finish, and Ctrl-C or SIGTERM keeps the finished rows
(exit 130/143). Every user error ends with one line on stderr and exit status 2; an output that fails,
or a cluster lost under the sweep, with exit status 1.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

from control.registry import controller_help, controller_option, is_plugin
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
from twin.errors import ParameterError, SimulationError, TwinError
from twin.paper.labels import FORMATS, figure_format
from twin.paper.sweep_figure import sweep_figure
from twin.plant.factors import check_values, gain_names, variation_names
from twin.plant.feed_drive import AXES
from twin.sim.batch import check_variants, run_chunk
from twin.sim.cluster import Cluster, add_dask_option
from twin.sim.result import RunReport
from twin.sim.simulation import RunConfig, prepare, run
from twin.startup import run_command

AXIS_METRICS = ("max_abs_error_m", "mean_abs_error_m", "rms_error_m", "table_max_abs_error_m",
                "table_mean_abs_error_m", "input_std_N", "max_abs_current_A")
"""Per-axis metrics of the CSV (``x1_max_abs_error_m``, ...)."""
TOTAL_METRICS = ("energy_electrical_J", "energy_no_regen_J", "energy_motion_J")
"""Whole-run metrics of the CSV."""
MAX_VARIANTS = 100_000
"""Most variants a sweep runs (beyond it a grid is a typo: 10 factors of 10 values)."""
UP_FRONT = 64
"""A sweep of up to this many variants is checked whole before it starts (a check copies the model,
about 2.5 ms: 100 000 of them would delay the first progress line by minutes)."""
CHUNKS_PER_THREAD = 4
"""On a cluster, chunks of at most --batch-size variants, and at least this many per worker thread
(a lost worker loses little, a slow one delays little)."""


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


def run_sweep_chunk(chunk: tuple[int, list[RunConfig]], nthread: int = 1) -> list[RunReport]:
    """A chunk of the sweep: one batch of a compiled law (twin.sim.batch.run_chunk), or the variants of a
    plug-in one after the other (a law in Python runs alone); as a batch, a variant stopped by a signal
    is the last."""
    configs = chunk[1]
    if not is_plugin(configs[0].controller):
        return run_chunk(chunk, nthread)
    reports: list[RunReport] = []
    for config in configs:
        reports.append(run(prepare(config)))
        if reports[-1].status == "interrupted":
            break
    return reports


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.sweep", description=__doc__.split("\n\n")[0])
    names = variation_names(gain_names(SMCGains), gain_names(SMCConstants))
    p.add_argument("--vary", type=variation_spec, action="append", required=True, metavar="NAME=VALUES",
                   help=f"a variation and its values (repeat for more): {', '.join(names)}; "
                        "factors on the MJCF's or the preset's values, disturbance_N in N")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="Monte Carlo: N variants drawn uniformly from the --vary ranges (LO:HI) with --seed, "
                        "instead of the grid of all combinations")
    p.add_argument("--controller", nargs="+", type=controller_option(open_loop=False), default=["asmcu"],
                   metavar="NAME|MODULE:CLASS", help=f"control laws to sweep: {controller_help()} (default: asmcu)")
    add_condition_arguments(p)
    p.add_argument("--threads", type=integer(0), default=0, metavar="N",
                   help="threads stepping the physics here (default: 0, all cores; a --dask worker runs one "
                        "chunk per thread)")
    p.add_argument("--batch-size", type=integer(1), default=256, metavar="N",
                   help="most variants simulated at once (default: %(default)s)")
    add_dask_option(p)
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
    # every value a factor can take (a range's samples lie between its ends): not 100 000 variants one by one
    for name, values in specs:
        for value in (values if isinstance(values, list) else list(values)):
            check_values({name: value}, gain_names(SMCGains), gain_names(SMCConstants))
    return chosen


def checked_up_front(chosen: list[tuple[tuple[str, float], ...]]) -> list[int]:
    """The variants checked before any row is written: all of a sweep of up to UP_FRONT variants, else those
    at each factor's lowest and highest value (the others are checked in their chunk, on the worker)."""
    if len(chosen) <= UP_FRONT:
        return list(range(len(chosen)))
    picks = set()
    for k in range(len(chosen[0])):
        column = [variant[k][1] for variant in chosen]
        picks |= {int(np.argmin(column)), int(np.argmax(column))}
    return sorted(picks)


def csv_header(names: list[str]) -> str:
    """The CSV's first line: controller, variant, the variations, status, then the metrics (SI)."""
    return _csv_lines([["controller", "variant", *names, "status", "simulated_s", *TOTAL_METRICS,
                        *(f"{axis}_{m}" for axis in AXES for m in AXIS_METRICS), "message"]])


def csv_rows(rows: list[tuple[str, int, tuple, RunReport]]) -> str:
    """The CSV lines of ``(controller, variant index, variant, report)`` rows."""
    return _csv_lines([controller, index, *(repr(v) for _, v in variant), report.status,
                       repr(report.simulated_s), *(repr(report.metric(m)) for m in TOTAL_METRICS),
                       *(repr(report.metric(m, axis)) for axis in AXES for m in AXIS_METRICS), report.message]
                      for controller, index, variant, report in rows)


def _csv_lines(rows) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


class CsvStream:
    """The sweep's CSV, written as the chunks finish (a reader sees every finished row; after a kill, the
    rows so far), in the order they finish; :meth:`close` puts the rows in the order of a local sweep."""

    def __init__(self, path: Path, header: str):
        self.path, self.header = path, header
        self.text: dict[tuple[int, int], str] = {}
        self.error: str | None = None
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = path.open("w")
        self._write(header)

    def add(self, key: tuple[int, int], text: str) -> None:
        """The lines of chunk ``key`` (controller, first variant)."""
        self.text[key] = text
        self._write(text)

    def _write(self, text: str) -> None:
        if self.error is None:
            try:
                self.file.write(text)
                self.file.flush()
            except OSError as exc:       # the disk filled: the rows stay in memory for the final write
                self.error = f"{self.path}: cannot write ({exc.strerror or exc})"

    def close(self) -> str | None:
        """Finish the file (sorted, atomically, unless it already is in order); the error, if writing failed."""
        with contextlib.suppress(OSError):
            self.file.close()
        keys = list(self.text)
        if self.error is not None or keys != sorted(keys):
            try:
                write_atomic(self.path, self.header + "".join(self.text[k] for k in sorted(keys)))
                self.error = None
            except OSError as exc:
                self.error = f"{self.path}: cannot write ({exc.strerror or exc})"
        return self.error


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


def summary(metric: str, results: dict[str, list[tuple[tuple, float]]]) -> str:
    """Per controller: its variants, those ok, and the best, median and worst of ``metric`` (values per variant)."""
    label, scale = _display(metric)
    lines = [f"{'controller':<11}{'variants':>9}{'ok':>6}  {label}: best / median / worst, worst variant"]
    for controller, runs in results.items():
        values = np.array([value for _, value in runs], dtype=float)
        ok = np.isfinite(values)
        line = f"{controller:<11}{len(runs):>9}{int(ok.sum()):>6}"
        if ok.any():
            worst = int(np.nanargmax(values))
            where = ", ".join(f"{n}={v:.4g}" for n, v in runs[worst][0])
            line += (f"  {np.nanmin(values) * scale:.4g} / {np.nanmedian(values) * scale:.4g} / "
                     f"{values[worst] * scale:.4g}  ({where})")
        lines.append(line)
    return "\n".join(lines)


class Sweep:
    """One sweep: its chunks of variants (run here or on a cluster), the CSV written as they finish, the
    progress line, and the plot and summary of the rows finished."""

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self._conditions = condition_fields(args)
        self.names = [name for name, _ in args.vary]
        self.plot = args.plot or args.out.with_suffix(f".{args.format or FORMATS[0]}")
        self.stream: CsvStream | None = None
        self.values: dict[tuple[int, int], list[tuple[tuple, float]]] = {}
        self.total = self.done = 0
        self.started, self.running_since = time.perf_counter(), None

    def run(self) -> None:
        """Check everything, then run the chunks until all are done (raises TwinError, SimulationError,
        KeyboardInterrupt; the rows finished by then are kept for :meth:`finish`)."""
        args = self.args
        self.fmt = figure_format(self.plot, args.format)
        check_distinct_outputs({"--out": args.out, "--plot": self.plot}, condition_inputs(args))
        for path in (args.out, self.plot):
            check_output_path(path)
        chosen = variations(args.vary, args.samples, args.seed)
        with contextlib.ExitStack() as stack:
            cluster = stack.enter_context(Cluster(args.dask)) if args.dask else None
            size = args.batch_size if cluster is None else max(1, min(
                args.batch_size, math.ceil(len(chosen) / (CHUNKS_PER_THREAD * cluster.threads()))))
            chunks = self._chunks(chosen, size)
            self.total = len(chosen) * len(args.controller)
            self.stream = CsvStream(args.out, csv_header(self.names))
            self._progress()
            work = ((start, [self._config(n, v) for v in variants]) for n, start, variants in chunks)
            # a cluster's workers run their chunks single-threaded, a process per core (twin.sim.cluster)
            finished = (cluster.results(run_sweep_chunk, list(work)) if cluster else
                        ((i, run_sweep_chunk(chunk, args.threads)) for i, chunk in enumerate(work)))
            for i, reports in finished:
                self._add(*chunks[i], reports)

    def _chunks(self, chosen: list[tuple], size: int) -> list[tuple[int, int, list[RunConfig]]]:
        """(controller, first variant, configurations) of every chunk, after the up-front checks (the
        configurations are made as a chunk is taken: 100 000 of them take 0.3 s)."""
        out = []
        for n in range(len(self.args.controller)):
            check_variants({i: self._config(n, chosen[i]) for i in checked_up_front(chosen)})
            out += [(n, start, chosen[start:start + size]) for start in range(0, len(chosen), size)]
        return out

    def _config(self, n: int, variant: tuple) -> RunConfig:
        return RunConfig(controller=self.args.controller[n], variation=variant, **self._conditions)

    def _add(self, n: int, start: int, variants: list[tuple], reports: list[RunReport]) -> None:
        """A chunk's finished variants into the CSV; a variant stopped by a signal ends the sweep."""
        done = [r for r in reports if r.status != "interrupted"]
        rows = [(self.args.controller[n], start + k, v, r) for k, (v, r) in enumerate(zip(variants, done))]
        self.stream.add((n, start), csv_rows(rows))
        self.values[n, start] = [(variant, metric_value(r, self.args.metric)) for _, _, variant, r in rows]
        self.done += len(done)
        self._progress()
        if any(r.signal for r in reports):      # stopped by a signal, or one came as the chunk finished
            stop = KeyboardInterrupt()
            stop.signal_name = next(r.signal for r in reports if r.signal)
            raise stop

    def _progress(self) -> None:
        now = time.perf_counter()
        self.running_since = self.running_since or now      # the time left from the runs' pace alone
        left = (f", about {(now - self.running_since) / self.done * (self.total - self.done):.0f} s left"
                if 0 < self.done < self.total else "")
        elapsed = now - self.started
        print(f"sweep: {self.done}/{self.total} runs ({elapsed:.1f} s{left})", file=sys.stderr, flush=True)

    def results(self) -> dict[str, list[tuple[tuple, float]]]:
        """The finished variants' plotted metric, per controller, in the sweep's order."""
        out: dict[str, list[tuple[tuple, float]]] = {c: [] for c in self.args.controller}
        for n, start in sorted(self.values):
            out[self.args.controller[n]] += self.values[n, start]
        return out

    def finish(self) -> list[str]:
        """Close the CSV and write the plot of the rows finished; the outputs that failed, one line each."""
        failed = [error for error in [self.stream.close()] if error]
        plotted = {c: runs for c, runs in self.results().items() if runs}
        if plotted:
            grid = self.args.samples is None
            try:
                write_atomic(self.plot, sweep_figure(self.names, grid, plotted, self.args.metric, self.fmt))
            except OSError as exc:      # checked before the sweep: the sweep stands, its output failed
                failed.append(f"{self.plot}: cannot write ({exc.strerror or exc})")
        return failed


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    sweep = Sweep(args)
    restore_signals = command_signals()
    stopped, status = None, 0
    try:
        sweep.run()
    except SimulationError as exc:      # the cluster was lost under the sweep
        stopped, status = f"error: {exc}", EXIT_RUN_FAILED
    except TwinError as exc:            # bad input, or a variant refused in its chunk
        stopped, status = f"error: {exc}", EXIT_USAGE
    except KeyboardInterrupt as exc:
        name = getattr(exc, "signal_name", "SIGINT")
        stopped, status = f"interrupted by {name}", EXIT_SIGNAL[name]
    finally:
        restore_signals()
    if sweep.stream is None:            # nothing ran, nothing is written
        print(f"{parser.prog}: {stopped}{' before the sweep' if status in EXIT_SIGNAL.values() else ''}",
              file=sys.stderr)
        return status
    failed = sweep.finish()
    print(summary(args.metric, sweep.results()))
    for error in failed:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
    if stopped:
        print(f"{parser.prog}: {stopped}; the {sweep.done} of {sweep.total} runs finished are written to {args.out}",
              file=sys.stderr)
        return status
    if failed:
        return EXIT_RUN_FAILED
    print(f"wrote {args.out} and {sweep.plot}")
    return 0


if __name__ == "__main__":
    run_command(main)
