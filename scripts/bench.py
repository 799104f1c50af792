"""What a control period costs against MuJoCo's own stepping, for single runs and for batches.

Single runs, in one process, on the shipped model, for the run's number of control periods:

- closed loop, per controller: ``twin.simulation.run`` with sensing, controller, drive, recording
  to memory (MemorySink) and metrics, no renders or recordings;
- bare: the same run's physics alone, ``mj_step(m, d, nsub)`` once per control period with the
  currents the closed loop applied replayed (the engine's cost for the run's physics steps, called
  as any closed loop must call it);

with the ratio closed loop / bare (target 1.3), the real-time factor and the process's peak
resident memory; then the cost of each part of a period (timeit), which says where the time goes.

Batches: the throughput in simulated control periods per second of single runs one after another
against ``twin.batch.run_batch`` on 1 and 2 threads (target: 1.6x on 2 cores), and the batch's
closed loop against its bare physics (``Batch.step``).

    python scripts/bench.py [--duration 2.6] [--repeat 3] [--variants 128] [--out docs/performance.md]

Prints the tables and the JSON, and writes them to ``--out``.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import mujoco
import mujoco.batch
import numpy as np

from control import CONTROLLERS
from twin.batch import run_batch
from twin.loop import divergence_reason, step_and_record
from twin.plant import AXES, CONTROL_PERIOD_S, DEFAULT_MODEL
from twin.recorder import MemorySink
from twin.report import DOCS, markdown_table, provenance, write_report
from twin.simulation import RunConfig, build_controller, prepare, run
from twin.variants import MACHINE_MODEL


def _peak_rss_MB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # Linux reports kB


def timed_run(controller: str, duration_s: float, model: Path = DEFAULT_MODEL) -> tuple[float, float]:
    """The closed loop of ``controller``: its wall time [s], then the wall time [s] of the bare
    physics of the same run, i.e. mj_step(m, d, nsub) once per period replaying its currents."""
    setup = prepare(RunConfig(controller=controller, duration_s=duration_s, model=model))
    law, memory = build_controller(setup), MemorySink()
    start = time.perf_counter()
    result, _ = run(setup, [memory], law)
    loop_s = time.perf_counter() - start
    if result.status != "ok":
        raise SystemExit(f"bench: {controller} {result.status}: {result.message}")
    plant = setup.plant
    currents = list(zip(*(memory[f"{axis}/current_A"].tolist() for axis in AXES)))
    plant.reset()
    plant.set_disturbance(setup.disturbance_N)
    model, data, nsub, ctrl = plant.model, plant.data, plant.substeps, plant.data.ctrl
    first, second = (ix.ctrl for ix in plant._index)
    step = mujoco.mj_step
    start = time.perf_counter()
    for i1, i2 in currents:
        ctrl[first] = i1
        ctrl[second] = i2
        step(model, data, nsub)
    return loop_s, time.perf_counter() - start


def period_parts_us(controller: str, number: int = 20000) -> dict[str, float]:
    """The cost of each part of one control period [us], each timed alone in a steady state."""
    setup = prepare(RunConfig(controller=controller, duration_s=1.0))
    law, plant, sensor, drive = build_controller(setup), setup.plant, setup.sensor, setup.drive
    ref = ([0.0] * 2, [0.0] * 2, [0.0] * 2)
    pos, vel = sensor.measure(plant)
    u = law.update(*ref, pos, vel)
    current = drive.apply(u, plant)
    block = np.empty((4, len(step_and_record(plant, plant.substeps, CONTROL_PERIOD_S, 0.0, *ref, pos, vel, u,
                                             current, law))))
    parts = {
        "mj_step (physics)": lambda: mujoco.mj_step(plant.model, plant.data, plant.substeps),
        "sensor": lambda: sensor.measure(plant),
        "controller": lambda: law.update(*ref, pos, vel),
        "divergence checks": lambda: divergence_reason(pos, ref[0], u),
        "drive": lambda: drive.apply(u, plant),
        "row (table state, record)": lambda: block.__setitem__(1, step_and_record(
            frozen, plant.substeps, CONTROL_PERIOD_S, 0.0, *ref, pos, vel, u, current, law)),
    }
    frozen = copy.copy(plant)               # the same plant, its step a no-op: the row's own cost
    frozen.step = lambda nstep: None
    return {name: min(timeit.repeat(f, number=number, repeat=3)) / number * 1e6 for name, f in parts.items()}


def batch_throughput(controller: str, variants: int, duration_s: float, singles: int) -> dict:
    """Simulated control periods per second: single runs in a row, the batch on 1 and 2 threads, and
    the batch's bare physics."""
    factors = np.linspace(0.8, 1.2, variants)
    configs = [RunConfig(controller=controller, duration_s=duration_s, variation=(("mass", float(f)),))
               for f in factors]
    periods = round(duration_s / CONTROL_PERIOD_S)
    start = time.perf_counter()
    for config in configs[:singles]:
        run(prepare(config))
    single = singles * periods / (time.perf_counter() - start)
    out = {"variants": variants, "duration_s": duration_s, "singles_timed": singles,
           "single_periods_per_s": single, "batch_periods_per_s": {}, "bare_batch_periods_per_s": {}}
    model = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    for threads in (1, 2):
        start = time.perf_counter()
        run_batch(configs, nthread=threads, batch_size=variants)
        out["batch_periods_per_s"][threads] = variants * periods / (time.perf_counter() - start)
        batch = mujoco.batch.Batch(model, variants, threads)
        batch.bind("ctrl")[:] = 0.5
        start = time.perf_counter()
        for _ in range(periods):
            batch.step(nstep=2)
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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=2.6, help="simulated seconds of a single run (default 2.6)")
    p.add_argument("--repeat", type=int, default=3, help="best of this many, interleaved (default 3)")
    p.add_argument("--variants", type=int, default=128, help="variants of the batch benchmark (default 128)")
    p.add_argument("--batch-duration", type=float, default=0.5, help="simulated seconds per variant (default 0.5)")
    p.add_argument("--singles", type=int, default=16, help="single runs timed for the batch comparison (default 16)")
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
    rows = [[c, f"{bare[c] / periods * 1e6:.2f}", f"{loop[c] / periods * 1e6:.2f}", f"{loop[c] / bare[c]:.2f}",
             f"{args.duration / loop[c]:.1f}"] for c in CONTROLLERS]
    machine = {c: [float("inf"), float("inf")] for c in CONTROLLERS}
    for _ in range(args.repeat):
        for c in CONTROLLERS:
            machine[c] = [min(a, b) for a, b in zip(machine[c], timed_run(c, args.duration, MACHINE_MODEL))]
    machine_rows = [[c, f"{bare[c] / periods * 1e6:.2f}", f"{m[1] / periods * 1e6:.2f}", f"{m[0] / periods * 1e6:.2f}",
                     f"{m[0] / m[1]:.2f}", f"{args.duration / m[0]:.1f}"] for c, m in machine.items()]
    parts = {c: period_parts_us(c) for c in ("asmcu", "cascade")}
    part_names = list(parts["asmcu"])
    part_rows = [[name, *(f"{parts[c][name]:.2f}" for c in parts)] for name in part_names]
    part_rows.append(["sum", *(f"{sum(parts[c].values()):.2f}" for c in parts)])
    batch = batch_throughput("asmcu", args.variants, args.batch_duration, args.singles)
    single = batch["single_periods_per_s"]
    batch_rows = [["single runs, one after another", "1", f"{single:,.0f}", "1.00", "-"]]
    for threads in (1, 2):
        closed, bare_b = batch["batch_periods_per_s"][threads], batch["bare_batch_periods_per_s"][threads]
        batch_rows.append([f"run_batch, {args.variants} variants", str(threads), f"{closed:,.0f}",
                           f"{closed / single:.2f}", f"{bare_b / closed:.2f}"])
    with tempfile.TemporaryDirectory() as tmp:
        long_run = soak(args.soak, Path(tmp)) if args.soak > 0 else None
    result: dict = {
        "machine": {"cpus": os.cpu_count(), "machine": platform.machine(), "processor": _cpu_name(),
                    "python": platform.python_version(), "mujoco": mujoco.__version__},
        "single": {"duration_s": args.duration, "periods": periods, "substeps": nsub, "repeat": args.repeat,
                   "bare_s": bare, "closed_loop_s": loop, "ratio": {c: loop[c] / bare[c] for c in CONTROLLERS},
                   "real_time_factor": {c: args.duration / loop[c] for c in CONTROLLERS}, "peak_rss_MB": rss},
        "machine_model": {"bare_s": {c: m[1] for c, m in machine.items()},
                          "closed_loop_s": {c: m[0] for c, m in machine.items()}},
        "period_parts_us": parts,
        "batch": batch,
        "soak": long_run,
    }
    lines = [
        "# Performance", "",
        provenance(" ".join(["python scripts/bench.py", *(sys.argv[1:] if argv is None else argv)]))
        + f" Machine: {_cpu_name()}, {os.cpu_count()} cores.", "",
        f"## Single runs: {args.duration:g} s simulated ({periods} control periods of {nsub} physics steps), "
        f"best of {args.repeat}", "",
        *markdown_table(["controller", "bare physics [us/period]", "closed loop [us/period]", "ratio",
                         "real-time factor"], rows), "",
        f"Peak resident memory of this process after all the single runs: {max(rss.values()):.0f} MB.", "",
        "## The machine model (`models/feed_drive_xy_machine.xml`), the same runs", "",
        "Axial compliance, LuGre and cogging elements (six passive dcmotors, two with LuGre state) and a current-loop "
        "filter on each motor, against the Table 1 plant's bare physics of the same controller:", "",
        *markdown_table(["controller", "Table 1 bare [us/period]", "machine bare [us/period]",
                         "machine closed loop [us/period]", "ratio", "real-time factor"], machine_rows), "",
        "## Where a period's time goes (us, each part timed alone)", "",
        *markdown_table(["part", *parts], part_rows), "",
        *explain_gap(result), "",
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


def explain_gap(result: dict) -> list[str]:
    """What the measured figures say about the 1.3x target, in words (every number measured)."""
    ratio, parts = result["single"]["ratio"], result["period_parts_us"]["asmcu"]
    met = [c for c, r in ratio.items() if r <= 1.3]
    physics = parts["mj_step (physics)"]
    python = sum(v for k, v in parts.items() if k != "mj_step (physics)")
    budget = 0.3 * physics
    batch = result["batch"]
    threads = max(batch["batch_periods_per_s"], key=batch["batch_periods_per_s"].get)
    best = batch["batch_periods_per_s"][threads] / batch["single_periods_per_s"]
    closed_to_bare = batch["bare_batch_periods_per_s"][threads] / batch["batch_periods_per_s"][threads]
    return [
        "Target (issue 7): a closed loop costs at most 1.3x the bare physics of the same run. "
        f"Met by {', '.join(met) if met else 'no controller'}; the ratios are "
        f"{min(ratio.values()):.2f} ({min(ratio, key=ratio.get)}) to {max(ratio.values()):.2f} "
        f"({max(ratio, key=ratio.get)}). Of ASMCU's period, the physics is {physics:.1f} us and the Python around "
        f"it {python:.1f} us: the control law {parts['controller']:.1f} us (two axes; eqs. 4-22 as small "
        f"functions on floats), recording the row {parts['row (table state, record)']:.1f} us, the sensor "
        f"{parts['sensor']:.1f} us, the drive {parts['drive']:.1f} us and the checks "
        f"{parts['divergence checks']:.1f} us, plus the loop that calls them. 1.3x would leave {budget:.1f} us for all "
        "of that, less than the control law alone takes in CPython; meeting it needs the period compiled (the laws "
        "in C through mjcb_control, or numba), which the twin has not done, because its laws are one Python code for "
        "single runs and batches. A batch pays that Python once per period for all its variants: "
        f"{best:.2f}x the throughput of single runs, its closed loop {closed_to_bare:.2f}x its own bare physics "
        "(below).",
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
