"""What recording costs: the same run with and without Rerun, MCAP and renders.

For ``python -m twin.run --controller asmcu`` in paper-sim, best of ``--repeat``, three cases: no
recording; ``--rrd`` and ``--mcap`` without renders; ``--rrd`` and ``--mcap`` with renders (the
target: at most 1.5x the run without them). Two measures: the whole command as a user runs it
(a subprocess, imports included), and the closed-loop run alone (in this process, after set-up,
until the files are finished), both with the recorders the CLI uses (files: a writer process
beside the simulation, twin.record.writer). Prints tables and JSON and writes docs/recording-benchmark.md.

    python scripts/bench_recording.py [--duration 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.record.options import RecordingOptions
from twin.record.writer import open_recorders
from twin.sim.simulation import RunConfig, build_controller, prepare, run


def _timed_run(duration: float, options: RecordingOptions) -> float:
    setup = prepare(RunConfig(controller="asmcu", duration_s=duration))
    controller = build_controller(setup)
    recorders = open_recorders(setup, options, controller.signal_names)
    start = time.perf_counter()
    result = run(setup, recorders.sinks, controller, recorders.block_steps)
    recorders.close()
    elapsed = time.perf_counter() - start
    if result.status != "ok":
        raise SystemExit(f"bench_recording: run {result.status}: {result.message}")
    return elapsed


def _timed_command(duration: float, options: list[str]) -> float:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "twin.run", "--controller", "asmcu", "--duration", str(duration),
                           *options], capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"bench_recording: {' '.join(options)}: {proc.stderr.strip()}")
    return elapsed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default 10)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", type=Path, default=DOCS / "recording-benchmark.md")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cases = {
            "no recording": RecordingOptions(),
            "--rrd --mcap --no-render": RecordingOptions(rrd=tmp / "a.rrd", mcap=tmp / "a.mcap", render=False),
            "--rrd --mcap (renders)": RecordingOptions(rrd=tmp / "b.rrd", mcap=tmp / "b.mcap"),
        }
        files = ["--rrd", str(tmp / "c.rrd"), "--mcap", str(tmp / "c.mcap")]
        flags = {"no recording": [], "--rrd --mcap --no-render": [*files, "--no-render"],
                 "--rrd --mcap (renders)": files}
        # interleaved repeats, best of each: the machine's load drifts less between the cases
        command = {name: math.inf for name in cases}
        loop = {name: math.inf for name in cases}
        for _ in range(args.repeat):
            for name in cases:
                command[name] = min(command[name], _timed_command(args.duration, flags[name]))
                loop[name] = min(loop[name], _timed_run(args.duration, cases[name]))
        sizes = {name: sum(os.path.getsize(f) for f in (opts.rrd, opts.mcap) if f) for name, opts in cases.items()}
    rows = [[name, f"{command[name]:.3f}", f"{command[name] / command['no recording']:.2f}", f"{loop[name]:.3f}",
             f"{loop[name] / loop['no recording']:.2f}", f"{sizes[name] / 1e6:.1f}"] for name in cases]
    result = {"duration_s": args.duration, "repeat": args.repeat, "command_s": command, "loop_s": loop,
              "command_ratio": {k: v / command["no recording"] for k, v in command.items()},
              "loop_ratio": {k: v / loop["no recording"] for k, v in loop.items()}, "bytes": sizes,
              "machine": {"cpus": os.cpu_count(), "machine": platform.machine(), "python": platform.python_version()}}
    lines = ["# Recording cost", "",
             provenance("python scripts/bench_recording.py") + f" {os.cpu_count()} cores. ASMCU in paper-sim, "
             f"{args.duration:g} s simulated, best of {args.repeat}. Command: `python -m twin.run` as a user runs it; "
             "loop: the closed-loop run alone.", "",
             *markdown_table(["recording", "command [s]", "ratio", "loop [s]", "ratio", "files [MB]"], rows), "",
             "```json", json.dumps(result, indent=2), "```"]
    write_report(args.out, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
