"""What a control period costs against MuJoCo's own stepping, for single runs, whole processes and batches.

Single runs, in one process, on the shipped model and the machine model, for the run's number of
control periods:

- closed loop, per controller: ``twin.sim.simulation.run`` (the compiled period: sensing, law, drive,
  bounds, the row; the metrics; no recording);
- bare: the same run's physics alone, ``mj_step(m, d, nsub)`` once per control period with the
  currents the closed loop applied replayed (the engine's cost for the run's physics steps);

with the ratio closed loop / bare (target 1.10), the real-time factor and the process's peak
resident memory.

Whole processes, as a user starts them: ``python -m twin.run --duration 120 --no-render`` against a
process that only loads the model and calls ``mj_step`` for the same steps (target 1.25), the start
of a ``--duration 0.01`` run with a warm compile cache (target 0.8 s), and ``python -m twin.sweep``
of 64 variants of 2 s on 2 threads against a process stepping ``mujoco.batch.Batch`` with 64 copies
(target 1.5).

Batches: the throughput in simulated control periods per second of single runs one after another
against ``twin.sim.batch.run_batch`` on 1 and 2 threads, and the batch's closed loop against its bare
physics (``Batch.step`` of the same number of copies; target 1.25).

    python scripts/bench.py [--duration 2.6] [--repeat 5] [--variants 64] [--out docs/performance.md]

Prints the tables and the JSON, and writes them to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import mujoco.batch
import numba
import numpy as np

from control import CONTROLLERS
from twin.paper.markdown import DOCS, markdown_table, provenance, write_report
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S, DEFAULT_MODEL, FeedDrive
from twin.plant.model_files import MACHINE_MODEL
from twin.sim.batch import run_batch
from twin.sim.loop import _Variants
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, build_controller, prepare, run


def _peak_rss_MB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # Linux reports kB


def timed_run(controller: str, duration_s: float, model: Path = DEFAULT_MODEL) -> tuple[float, float]:
    """The closed loop of ``controller``: its wall time [s], then the wall time [s] of the bare
    physics of the same run, i.e. mj_step(m, d, nsub) once per period replaying its currents."""
    setup = prepare(RunConfig(controller=controller, duration_s=duration_s, model=model))
    law, memory = build_controller(setup), MemorySink()
    result = run(setup, [memory], law)         # the currents to replay (and the compile cache warm)
    if result.status != "ok":
        raise SystemExit(f"bench: {controller} {result.status}: {result.message}")
    start = time.perf_counter()
    run(setup, [], law)
    loop_s = time.perf_counter() - start
    plant = setup.plant
    currents = list(zip(*(memory[f"{axis}/current_A"].tolist() for axis in AXES)))
    plant.reset()
    plant.set_disturbance(setup.disturbance_N)
    model, data, nsub, ctrl = plant.model, plant.data, plant.substeps, plant.data.ctrl
    first, second = plant.layout()["ctrl"]
    step = mujoco.mj_step
    start = time.perf_counter()
    for i1, i2 in currents:
        ctrl[first] = i1
        ctrl[second] = i2
        step(model, data, nsub)
    return loop_s, time.perf_counter() - start


def period_without_physics_us(controller: str, duration_s: float, repeat: int) -> float:
    """The compiled period alone [us]: the closed loop's blocks run with MuJoCo's steps left out
    (nsub = 0), best of ``repeat``: what the twin adds to the physics, free of the physics' own
    run-to-run spread (which the ratios above carry)."""
    setup = prepare(RunConfig(controller=controller, duration_s=duration_s))
    periods = round(duration_s / CONTROL_PERIOD_S)
    best = float("inf")
    for _ in range(repeat):
        variants = _Variants([setup.plant], [build_controller(setup)], setup.drive, setup.sensor, 0,
                             CONTROL_PERIOD_S, periods, 1, False)
        with variants.threads():
            start = time.perf_counter()
            variants.block(0, periods, setup.trajectory, [[]])
            best = min(best, time.perf_counter() - start)
    return best / periods * 1e6


def process_times(duration_s: float, repeat: int, tmp: Path) -> dict:
    """Wall times [s] of whole processes (best of ``repeat``): twin.run for ``duration_s`` without renders,
    a process that only loads the model and steps it as long, and twin.run for 0.01 s (warm cache)."""
    nsub = FeedDrive(DEFAULT_MODEL).substeps
    periods = round(duration_s / CONTROL_PERIOD_S)
    bare = ("import mujoco\n"
            f"m = mujoco.MjModel.from_xml_path({str(DEFAULT_MODEL)!r}); d = mujoco.MjData(m)\n"
            f"for _ in range({periods}): mujoco.mj_step(m, d, {nsub})\n")
    commands = {
        "twin.run": [sys.executable, "-m", "twin.run", "--duration", f"{duration_s:g}", "--no-render"],
        "bare": [sys.executable, "-c", bare],
        "twin.run 0.01 s": [sys.executable, "-m", "twin.run", "--duration", "0.01", "--no-render"],
    }
    return {name: _best_wall_s(command, repeat, tmp) for name, command in commands.items()}


def sweep_times(variants: int, duration_s: float, repeat: int, tmp: Path) -> dict:
    """Wall times [s] (best of ``repeat``) of ``python -m twin.sweep`` of ``variants`` mass factors on 2
    threads, and of a process stepping mujoco.batch.Batch with as many copies as long."""
    nsub = FeedDrive(DEFAULT_MODEL).substeps
    periods = round(duration_s / CONTROL_PERIOD_S)
    bare = ("import mujoco, mujoco.batch\n"
            f"m = mujoco.MjModel.from_xml_path({str(DEFAULT_MODEL)!r}); b = mujoco.batch.Batch(m, {variants}, 2)\n"
            "b.bind('ctrl')[:] = 0.5\n"
            f"for _ in range({periods}): b.step(nstep={nsub})\n")
    commands = {
        "twin.sweep": [sys.executable, "-m", "twin.sweep", "--vary", f"inertia=0.8:1.2:{variants}", "--duration",
                       f"{duration_s:g}", "--threads", "2", "--out", str(tmp / "sweep.csv")],
        "bare batch": [sys.executable, "-c", bare],
    }
    return {name: _best_wall_s(command, repeat, tmp) for name, command in commands.items()}


def _best_wall_s(command: list[str], repeat: int, cwd: Path) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"bench: {' '.join(command[:4])} failed: {proc.stderr.strip()}")
        best = min(best, time.perf_counter() - start)
    return best


def batch_throughput(controller: str, variants: int, duration_s: float, singles: int) -> dict:
    """Simulated control periods per second: single runs in a row, the batch on 1 and 2 threads, and
    the batch's bare physics."""
    factors = np.linspace(0.8, 1.2, variants)
    configs = [RunConfig(controller=controller, duration_s=duration_s, variation=(("inertia", float(f)),))
               for f in factors]
    periods = round(duration_s / CONTROL_PERIOD_S)
    start = time.perf_counter()
    for config in configs[:singles]:
        run(prepare(config))
    single = singles * periods / (time.perf_counter() - start)
    out = {"variants": variants, "duration_s": duration_s, "singles_timed": singles,
           "single_periods_per_s": single, "batch_periods_per_s": {}, "bare_batch_periods_per_s": {}}
    model = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    nsub = FeedDrive(DEFAULT_MODEL).substeps
    for threads in (1, 2):
        start = time.perf_counter()
        run_batch(configs, nthread=threads, batch_size=variants)
        out["batch_periods_per_s"][threads] = variants * periods / (time.perf_counter() - start)
        batch = mujoco.batch.Batch(model, variants, threads)
        batch.bind("ctrl")[:] = 0.5
        start = time.perf_counter()
        for _ in range(periods):
            batch.step(nstep=nsub)
        out["bare_batch_periods_per_s"][threads] = variants * periods / (time.perf_counter() - start)
    return out


def _rss_MB(pid: int) -> float:
    """Resident memory of process ``pid`` and its children [MB] (0 once it has gone): the sum of
    their proportional set sizes, which counts the pages a forked child shares with its parent once."""
    total = 0.0
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                total += float(line.split()[1]) / 1024.0
        for task in Path(f"/proc/{pid}/task").iterdir():
            for child in (task / "children").read_text().split():
                total += _rss_MB(int(child))
    except (OSError, ValueError):
        pass
    return total


def soak(duration_s: float, tmp: Path) -> dict:
    """``python -m twin.run --duration D --rrd --mcap`` (renders on) as a user runs it, its resident
    memory (with the render worker) sampled every second: is it bounded?"""
    command = [sys.executable, "-m", "twin.run", "--controller", "asmcu", "--duration", str(duration_s),
               "--rrd", str(tmp / "soak.rrd"), "--mcap", str(tmp / "soak.mcap")]
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    samples = []
    while proc.poll() is None:
        samples.append((time.perf_counter() - start, _rss_MB(proc.pid)))
        time.sleep(1.0)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"bench: soak run failed: {proc.stderr.read().strip()}")
    rss = [m for _, m in samples if m > 1.0]        # a sample taken before the interpreter was up reads ~0
    return {"duration_s": duration_s, "wall_s": wall, "peak_rss_MB": max(rss, default=0.0),
            "rss_MB_by_quarter": [float(part.max()) for part in np.array_split(np.array(rss), 4) if part.size],
            "files_MB": {f.name: f.stat().st_size / 1e6 for f in (tmp / "soak.rrd", tmp / "soak.mcap")}}


BEFORE = {
    "commit": "75a03ff",
    "closed_loop_us": {"asmc": 31.06, "asmcig": 29.39, "smcu": 31.88, "asmcu": 33.03, "cascade": 27.54},
    "ratio": {"asmc": 2.27, "asmcig": 2.14, "smcu": 2.34, "asmcu": 2.42, "cascade": 2.01},
    "machine_ratio": {"asmc": 2.11, "asmcig": 2.24, "smcu": 2.43, "asmcu": 2.48, "cascade": 2.12},
    "batch_closed_to_bare_2_threads": 3.55,
}
"""What this script measured before the period was compiled (the laws and the loop in Python), at the
commit named, on the same 2-core machine: the figures the new ones stand next to."""
TARGETS = {"single": 1.10, "process": 1.25, "start_s": 0.8, "sweep": 1.5, "batch": 1.25}
"""The targets of issue 13 (ratios to MuJoCo's own stepping; the start in seconds)."""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=2.6, help="simulated seconds of a single run (default 2.6)")
    p.add_argument("--repeat", type=int, default=5, help="best of this many, interleaved (default 5)")
    p.add_argument("--variants", type=int, default=64, help="variants of the batch benchmark (default 64)")
    p.add_argument("--batch-duration", type=float, default=2.0, help="simulated seconds per variant (default 2)")
    p.add_argument("--singles", type=int, default=16, help="single runs timed for the batch comparison (default 16)")
    p.add_argument("--process-duration", type=float, default=120.0,
                   help="simulated seconds of the whole-process twin.run (default 120)")
    p.add_argument("--sweep-variants", type=int, default=64, help="variants of the whole-process sweep (default 64)")
    p.add_argument("--sweep-duration", type=float, default=2.0, help="simulated seconds per sweep variant (default 2)")
    p.add_argument("--soak", type=float, default=600.0,
                   help="simulated seconds of the memory soak with --rrd and --mcap (default 600; 0 skips it)")
    p.add_argument("--out", type=Path, default=DOCS / "performance.md")
    args = p.parse_args(argv)

    periods = round(args.duration / CONTROL_PERIOD_S)
    nsub = prepare(RunConfig(duration_s=args.duration)).plant.substeps
    loop, bare, rss = {c: float("inf") for c in CONTROLLERS}, {c: float("inf") for c in CONTROLLERS}, {}
    for _ in range(args.repeat):          # interleaved, best of each: the machine's speed drifts
        for c in CONTROLLERS:
            loop_s, bare_s = timed_run(c, args.duration)
            loop[c], bare[c] = min(loop[c], loop_s), min(bare[c], bare_s)
            rss[c] = _peak_rss_MB()
    machine = {c: [float("inf"), float("inf")] for c in CONTROLLERS}
    for _ in range(args.repeat):
        for c in CONTROLLERS:
            machine[c] = [min(a, b) for a, b in zip(machine[c], timed_run(c, args.duration, MACHINE_MODEL))]
    alone = {c: period_without_physics_us(c, args.duration, args.repeat) for c in CONTROLLERS}
    batch = batch_throughput("asmcu", args.variants, args.batch_duration, args.singles)
    with tempfile.TemporaryDirectory() as tmp:
        processes = process_times(args.process_duration, args.repeat, Path(tmp))
        sweep = sweep_times(args.sweep_variants, args.sweep_duration, args.repeat, Path(tmp))
        long_run = soak(args.soak, Path(tmp)) if args.soak > 0 else None
    result: dict = {
        "machine": {"cpus": os.cpu_count(), "machine": platform.machine(), "processor": _cpu_name(),
                    "python": platform.python_version(), "mujoco": mujoco.__version__, "numba": numba.__version__},
        "single": {"duration_s": args.duration, "periods": periods, "substeps": nsub, "repeat": args.repeat,
                   "bare_s": bare, "closed_loop_s": loop, "ratio": {c: loop[c] / bare[c] for c in CONTROLLERS},
                   "real_time_factor": {c: args.duration / loop[c] for c in CONTROLLERS}, "peak_rss_MB": rss,
                   "period_without_physics_us": alone},
        "machine_model": {"bare_s": {c: m[1] for c, m in machine.items()},
                          "closed_loop_s": {c: m[0] for c, m in machine.items()},
                          "ratio": {c: m[0] / m[1] for c, m in machine.items()}},
        "process_s": {"duration_s": args.process_duration, **processes},
        "sweep_s": {"variants": args.sweep_variants, "duration_s": args.sweep_duration, **sweep},
        "batch": batch,
        "soak": long_run,
        "before": BEFORE,
        "targets": TARGETS,
    }
    us = 1e6 / periods
    rows = [[c, f"{bare[c] * us:.2f}", f"{loop[c] * us:.2f}", f"{alone[c]:.2f}", f"{loop[c] / bare[c]:.3f}",
             f"{BEFORE['ratio'][c]:.2f}", f"{args.duration / loop[c]:.1f}"] for c in CONTROLLERS]
    machine_rows = [[c, f"{m[1] * us:.2f}", f"{m[0] * us:.2f}", f"{m[0] / m[1]:.3f}",
                     f"{BEFORE['machine_ratio'][c]:.2f}", f"{args.duration / m[0]:.1f}"] for c, m in machine.items()]
    single = batch["single_periods_per_s"]
    batch_rows = [["single runs, one after another", "1", f"{single:,.0f}", "1.00", "-"]]
    for threads in (1, 2):
        closed, bare_b = batch["batch_periods_per_s"][threads], batch["bare_batch_periods_per_s"][threads]
        batch_rows.append([f"run_batch, {args.variants} variants", str(threads), f"{closed:,.0f}",
                           f"{closed / single:.2f}", f"{bare_b / closed:.3f}"])
    process_rows = [
        [f"`python -m twin.run --duration {args.process_duration:g} --no-render`", f"{processes['twin.run']:.2f}",
         f"{processes['bare']:.2f}", f"{processes['twin.run'] / processes['bare']:.3f}", f"{TARGETS['process']}"],
        [f"`python -m twin.sweep --vary inertia=0.8:1.2:{args.sweep_variants} --duration {args.sweep_duration:g} "
         "--threads 2`", f"{sweep['twin.sweep']:.2f}", f"{sweep['bare batch']:.2f}",
         f"{sweep['twin.sweep'] / sweep['bare batch']:.3f}", f"{TARGETS['sweep']}"],
    ]
    lines = [
        "# Performance", "",
        provenance(" ".join(["python scripts/bench.py", *(sys.argv[1:] if argv is None else argv)]))
        + f" Machine: {_cpu_name()}, {os.cpu_count()} cores; numba {numba.__version__}.", "",
        *verdict(result), "",
        f"## Single runs: {args.duration:g} s simulated ({periods} control periods of {nsub} physics steps), "
        f"best of {args.repeat}", "",
        f"\"before\" is this script's ratio at commit {BEFORE['commit']}, when the laws and the loop ran in Python "
        "(same machine).", "",
        *markdown_table(["controller", "bare physics [us/period]", "closed loop [us/period]",
                         "the period without the physics [us]", "ratio", "ratio before", "real-time factor"], rows), "",
        "The period without the physics is the closed loop's blocks with MuJoCo's steps left out: what the twin "
        "adds, measured apart from the physics, whose own spread from run to run (a few percent here) the ratios "
        "carry.", "",
        f"Peak resident memory of this process after all the single runs: {max(rss.values()):.0f} MB.", "",
        "## The machine model (`models/feed_drive_xy_machine.xml`), the same runs", "",
        "Axial compliance, LuGre and cogging elements (six passive dcmotors, two with LuGre state) and a current-loop "
        "filter on each motor:", "",
        *markdown_table(["controller", "machine bare [us/period]", "machine closed loop [us/period]", "ratio",
                         "ratio before", "real-time factor"], machine_rows), "",
        f"## Whole processes, best of {args.repeat} (the bare processes only load the model and step it as long)", "",
        *markdown_table(["process", "wall [s]", "bare [s]", "ratio", "target"], process_rows), "",
        f"Start of `python -m twin.run --duration 0.01 --no-render` with a warm compile cache: "
        f"{processes['twin.run 0.01 s']:.2f} s (target {TARGETS['start_s']} s).", "",
        f"## Batches: ASMCU, {args.variants} mass variants of {args.batch_duration:g} s", "",
        *markdown_table(["", "threads", "control periods / s", "throughput vs single", "closed loop / bare batch"],
                        batch_rows), "",
    ]
    if long_run is not None:
        lines += [f"## Memory of a {args.soak:g} s run with --rrd, --mcap and renders (target: under 500 MB)", "",
                  *markdown_table(["peak RSS [MB]", "RSS per quarter of the run [MB]", "wall time [s]",
                                   "files [MB]"],
                                  [[f"{long_run['peak_rss_MB']:.0f}",
                                    ", ".join(f"{m:.0f}" for m in long_run["rss_MB_by_quarter"]),
                                    f"{long_run['wall_s']:.0f}",
                                    ", ".join(f"{k} {v:.0f}" for k, v in long_run["files_MB"].items())]]), ""]
    lines += [
        "```json", json.dumps(result, indent=2), "```",
    ]
    write_report(args.out, lines)
    return 0


def verdict(result: dict) -> list[str]:
    """Each target of issue 13 against what was measured, in words (every number measured)."""
    single = result["single"]
    ratio = single["ratio"]
    worst = max(ratio, key=ratio.get)
    alone = max(single["period_without_physics_us"].values())
    physics_us = min(single["bare_s"].values()) / single["periods"] * 1e6
    process = result["process_s"]["twin.run"] / result["process_s"]["bare"]
    start = result["process_s"]["twin.run 0.01 s"]
    sweep = result["sweep_s"]["twin.sweep"] / result["sweep_s"]["bare batch"]
    batch = result["batch"]
    inside = batch["bare_batch_periods_per_s"][2] / batch["batch_periods_per_s"][2]

    def met(value: float, target: float) -> str:
        return "met" if value <= target else "NOT met"

    return [
        "Targets (issue 13), each measured below:", "",
        f"- closed loop / bare `mj_step` of the same run, every controller: at most {ratio[worst]:.3f} ({worst}); "
        f"target {TARGETS['single']}: {met(ratio[worst], TARGETS['single'])}. The period without the physics costs "
        f"{alone:.2f} us at most, {alone / physics_us * 100:.1f} % of the physics' {physics_us:.1f} us.",
        f"- whole `twin.run` process / a process that only steps the model: {process:.3f}; target "
        f"{TARGETS['process']}: {met(process, TARGETS['process'])}.",
        f"- start of a 0.01 s run, warm cache: {start:.2f} s; target {TARGETS['start_s']} s: "
        f"{met(start, TARGETS['start_s'])}.",
        f"- whole `twin.sweep` process / a process stepping `mujoco.batch.Batch`: {sweep:.3f}; target "
        f"{TARGETS['sweep']}: {met(sweep, TARGETS['sweep'])}.",
        f"- the batch's closed loop / its bare `Batch.step`, 2 threads: {inside:.3f}; target {TARGETS['batch']}: "
        f"{met(inside, TARGETS['batch'])}.",
    ]


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    sys.exit(main())
