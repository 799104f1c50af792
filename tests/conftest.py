"""Shared fixtures (helpers.py holds the shared functions)."""

from __future__ import annotations

import pytest

from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive
from twin.sim.simulation import RunConfig, compile_ahead


@pytest.fixture(scope="session")
def plant() -> FeedDrive:
    return FeedDrive(DEFAULT_MODEL)


@pytest.fixture(scope="session", autouse=True)
def compiled_periods(tmp_path_factory) -> None:
    """Every built-in law's compiled period in the cache before any test runs a command line: on a
    fresh clone the first command to need one would otherwise compile it and say so on stderr,
    which the tests of one-line messages would count, depending on the order the tests run in."""
    excitation = tmp_path_factory.mktemp("excitation") / "hold.csv"
    excitation.write_text("t,i1,i2\n0,0,0\n0.001,0,0\n")
    compile_ahead([RunConfig(controller="asmcu"), RunConfig(controller="cascade"),
                   RunConfig(controller="open-loop", excitation=excitation)])
