"""Record the golden per-period tables of tests/test_golden.py: tests/data/golden.json.

For a few short runs (every controller in paper-sim and paper-experiment, and the machine model),
the whole per-period record (every column of every control period, as the sinks receive it) is
kept as digests of 100-period blocks per column, 8 bytes each: a rewrite of the laws, the loop or
the drive that changes any bit of any signal fails the test, which names the column and the block.
Re-record only for a change that is meant to change the numbers, and say so in the commit.

    python scripts/make_golden.py
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from twin.plant.model_files import MACHINE_MODEL
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run

OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "golden.json"
BLOCK = 100
"""Control periods per digest."""
DURATION_S = 0.3
"""Long enough for x1's break-away (10 ms) and x2's start (0.2 s)."""

RUNS = {
    **{f"{c}-{s}": RunConfig(controller=c, scenario=s, duration_s=DURATION_S)
       for c in ("asmc", "asmcig", "smcu", "asmcu", "cascade") for s in ("paper-sim", "paper-experiment")},
    **{f"{c}-paper-experiment-machine": RunConfig(controller=c, scenario="paper-experiment", model=MACHINE_MODEL,
                                                  duration_s=DURATION_S) for c in ("asmcu", "cascade")},
}
"""Golden run name -> its configuration (paths relative to the repository are not stored)."""


def digests(config: RunConfig) -> dict:
    """The run's columns and, per column, the digests of its 100-period blocks (hex)."""
    memory = MemorySink()
    result = run(prepare(config), [memory])
    table = np.ascontiguousarray(memory.table())
    return {"status": result.status, "periods": int(table.shape[0]),
            "columns": {name: [hashlib.blake2b(table[start:start + BLOCK, j].tobytes(), digest_size=8).hexdigest()
                               for start in range(0, table.shape[0], BLOCK)]
                        for j, name in enumerate(memory.columns)}}


def main() -> int:
    golden = {"mujoco": mujoco.__version__, "numpy": np.__version__, "block_periods": BLOCK,
              "runs": {name: digests(config) for name, config in RUNS.items()}}
    OUT.write_text(json.dumps(golden, indent=1) + "\n")
    print(f"wrote {OUT} ({len(RUNS)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
