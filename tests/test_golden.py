"""Every bit of every recorded signal of a few short runs equals the golden record (scripts/make_golden.py)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "make_golden.py"
_spec = importlib.util.spec_from_file_location("make_golden", SCRIPT)
make_golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_golden)
GOLDEN = json.loads(make_golden.OUT.read_text())


@pytest.mark.parametrize("name", list(make_golden.RUNS))
def test_run_matches_its_golden_record(name):
    """Same status, same columns, and every 100-period block of every column bit-identical."""
    expected, actual = GOLDEN["runs"][name], make_golden.digests(make_golden.RUNS[name])
    assert actual["status"] == expected["status"] and actual["periods"] == expected["periods"]
    assert list(actual["columns"]) == list(expected["columns"])
    for column, blocks in expected["columns"].items():
        for block, (want, got) in enumerate(zip(blocks, actual["columns"][column])):
            assert got == want, (f"{name}: column {column} first differs in periods "
                                 f"{block * GOLDEN['block_periods']}-{(block + 1) * GOLDEN['block_periods'] - 1}")
