"""Named scenarios: the conditions of the paper's results, so one option reproduces them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Scenario:
    """The conditions of a run that are not the controller.

    Attributes:
        name: what users select it by (``--scenario``).
        description: one line for ``--help`` and the docs.
        trajectory: named trajectory or CSV.
        disturbance_N: external disturbance d per axis [N], eq. (3) sign.
        preset: gain table of the sliding-mode controllers (``sim``: Table 2, ``experiment``: Table 3).
        sensing: measurement profile (``ideal``: exact encoder angle and shaft speed).
    """

    name: str
    description: str
    trajectory: str
    disturbance_N: tuple[float, ...]
    preset: str
    sensing: str


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("paper-sim", "Table 4: nominal trajectory, d = 30 N, ideal measurement, Table 2 gains",
             trajectory="nominal", disturbance_N=(30.0, 30.0), preset="sim", sensing="ideal"),
)}
"""Scenario name -> scenario."""

DEFAULT_SCENARIO = "paper-sim"
