"""Reproduce sections V and VI of the paper from one command: ``python -m twin.reproduce``.

Reproduces: Table 4 (simulation) and Table 5 (experiment, five trials) next to the paper's numbers,
Figs. 3-4 (reference positions, velocities), 6-7 (simulated tracking errors, control inputs),
8-10 (experimental tracking errors, maximum error per trial, control inputs), 11 (uncertainty
states), 12 (adaptive gains), 13 (energy per trial), 14-15 (errors and inputs under similar
tracking performance), 16 (Je and Be of the plant changed by +-10 %), 17 (200 mm/s), a contouring
test the paper names as future work (a circle interpolated by both axes), and a row for every claim
of the abstract and conclusion saying whether the twin reproduces it. Writes ``results.md`` and
``figures/*.png`` (or ``.svg``, ``.pdf``) into ``--out``, by default ``./reproduction/`` (the
repository's own docs/results.md is written with ``--out docs``); every number and curve in them is
measured by the run. A run with --duration or --seeds other than the defaults says at its top that
its verdicts are not comparable to the paper's.

    python -m twin.reproduce [--duration S] [--seeds N] [--processes N] [--out DIR] [--format png|svg|pdf]

All runs are independent and go to a pool of processes (one per core), with a progress bar. The
runs are twin.paper.jobs, the numbers and tables twin.paper.analysis, the text twin.paper.report
(its prose in twin/paper/templates/*.md).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from twin.cli import Parser, guarded, integer, positive
from twin.errors import TwinError
from twin.paper.analysis import Results
from twin.paper.jobs import build_jobs, run_jobs
from twin.paper.labels import FORMATS
from twin.paper.markdown import write_report
from twin.paper.report import PAPER_TRIALS, draw_figures, results_text
from twin.plant.feed_drive import DEFAULT_MODEL
from twin.sim.cluster import add_dask_option
from twin.startup import run_command

DEFAULT_OUT = Path("reproduction")
"""Where the report goes by default: a folder of the working directory, never the installed package."""


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=positive("s"), default=None,
                   help="simulated seconds of every run (default: each trajectory's own; shorter for a quick check)")
    p.add_argument("--seeds", type=integer(1), default=PAPER_TRIALS,
                   help="trials per controller in the experiment (default: %(default)s, the paper's)")
    p.add_argument("--processes", type=integer(1), default=os.cpu_count() or 1,
                   help="worker processes (default: one per core)")
    add_dask_option(p)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help="where results.md and figures/ go (default: ./%(default)s/ in the working directory; "
                        "the repository's docs/results.md: --out docs)")
    p.add_argument("--format", choices=FORMATS, default=FORMATS[0],
                   help="the figures' file format: png (150 dpi), svg or pdf (vector) (default: %(default)s)")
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
    created = not args.out.exists()
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        if not os.access(args.out, os.W_OK):
            raise TwinError(f"{args.out}: cannot write there")
        if not DEFAULT_MODEL.is_file():
            raise TwinError(f"{DEFAULT_MODEL}: the shipped model is missing")
        jobs = build_jobs(args.duration, args.seeds)
        results = Results(run_jobs(jobs, args.processes, progress=not args.no_progress, dask=args.dask), args.seeds)
        # Everything is written beside the outputs first and moved into place at the end: an interrupt,
        # a failed run or a full disk leaves the previous report whole, never half of a new one.
        with tempfile.TemporaryDirectory(prefix=".reproduce-", dir=args.out) as staging:
            staged = Path(staging)
            figs = draw_figures(results, staged / "figures", args.format)
            text = results_text(results, figs, staged, command, time.perf_counter() - start, args.seeds,
                                args.duration)
            write_report(staged / "results.md", [text])
            (args.out / "figures").mkdir(exist_ok=True)
            for figure in sorted((staged / "figures").iterdir()):
                os.replace(figure, args.out / "figures" / figure.name)
            os.replace(staged / "results.md", args.out / "results.md")
    except OSError as exc:
        raise TwinError(f"{exc.filename or args.out}: {exc.strerror or exc}") from None
    finally:
        if created and args.out.is_dir() and not any(args.out.iterdir()):
            args.out.rmdir()            # "nothing written" leaves no empty folder either
    return 0


if __name__ == "__main__":
    run_command(main)
