"""How long a trajectory CSV takes to load, by its number of rows: ``python scripts/bench_csv.py``.

Writes CSVs of 10^4 to 10^6 rows (a 0.2 ms sine of 1 mm, the fastest sampling a user would
export) into a temporary folder and prints the seconds twin.reference.trajectory.load_csv takes
for each: parsing, checks and the least-squares spline fit of both axes. The time should grow
with the rows, not their square.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from twin.reference.trajectory import load_csv


def write_csv(path: Path, rows: int, spacing_s: float = 2e-4) -> None:
    t = np.arange(rows) * spacing_s
    x = 1e-3 * np.sin(2 * np.pi * 0.5 * t)
    np.savetxt(path, np.c_[t, x, -x], delimiter=",", header="t,x1,x2", comments="", fmt="%.9g")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rows", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm.csv"
        write_csv(warm, 100)
        load_csv(warm)
        print(f"{'rows':>10} {'load s':>8} {'us/row':>8}")
        for rows in args.rows:
            path = Path(tmp) / f"{rows}.csv"
            write_csv(path, rows)
            start = time.perf_counter()
            load_csv(path)
            elapsed = time.perf_counter() - start
            print(f"{rows:>10} {elapsed:>8.2f} {elapsed / rows * 1e6:>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
