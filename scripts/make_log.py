"""Write a drive's log made by the twin, for python -m twin.identify (docs/calibration.md).

An open-loop run of two sines of current per axis (twin.identify.default_excitation: +-0.1 m/s with
frequent reversals, inside the travel) on a model, with the ``realistic`` profile by default: the
17-bit encoder's quantised, jittered position and the applied current with its noise and ripple,
as a drive records them. Columns t,x1,x2,i1,i2 (s, m, A), one row per control period (5 kHz).

    python scripts/make_log.py --model models/feed_drive_xy.xml --out log.csv [--duration 4] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from twin.cli import check_distinct_outputs, check_output_path
from twin.errors import TwinError
from twin.identify import default_excitation
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S, DEFAULT_MODEL, FeedDrive
from twin.plant.profiles import PROFILES
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run


def make_log(model: Path, out: Path, duration_s: float = 4.0, seed: int = 0, profile: str = "realistic") -> Path:
    """Simulate the excitation on ``model`` and write its log to ``out``."""
    kmu = [p.Kmu for p in FeedDrive(model).params]
    t = np.arange(0.0, duration_s, CONTROL_PERIOD_S)
    currents = np.array([default_excitation(float(tk)) for tk in t]) / np.array(kmu)
    with tempfile.TemporaryDirectory() as tmp:
        excitation = Path(tmp) / "excitation.csv"
        np.savetxt(excitation, np.column_stack([t, currents]), delimiter=",", header="t,i1,i2", comments="",
                   fmt="%.17g")
        memory = MemorySink()
        result = run(prepare(RunConfig(controller="open-loop", excitation=excitation, model=model,
                                          profile=profile, seed=seed, duration_s=duration_s)), [memory])
    if result.status != "ok":
        raise SystemExit(f"make_log: the run {result.status}: {result.message}")
    columns = [memory["time_s"], *(memory[f"{a}/meas/pos_m"] for a in AXES), *(memory[f"{a}/current_A"] for a in AXES)]
    np.savetxt(out, np.column_stack(columns), delimiter=",", header="t,x1,x2,i1,i2", comments="", fmt="%.17g")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--duration", type=float, default=4.0, help="seconds (default 4)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", default="realistic", help="ideal or realistic (default)")
    args = p.parse_args(argv)
    if not (math.isfinite(args.duration) and 0.0 < args.duration <= 3600.0):
        p.error(f"--duration must be between 0 and 3600 s, got {args.duration:g}")
    if args.profile not in PROFILES:
        p.error(f"--profile must be one of {', '.join(PROFILES)}, got {args.profile!r}")
    try:
        check_distinct_outputs({"--out": args.out}, {"--model": args.model})
        check_output_path(args.out)
        print(f"wrote {make_log(args.model, args.out, args.duration, args.seed, args.profile)}")
    except TwinError as exc:
        print(f"make_log.py: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
