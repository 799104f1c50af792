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
        profile: measurement and drive profile (twin.plant.profiles: ``ideal``, ``realistic``).
    """

    name: str
    description: str
    trajectory: str
    disturbance_N: tuple[float, ...]
    preset: str
    profile: str


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("paper-sim", "Table 4: nominal trajectory, d = 30 N, ideal measurement, Table 2 gains",
             trajectory="nominal", disturbance_N=(30.0, 30.0), preset="sim", profile="ideal"),
    # The paper applies no artificial disturbance in the experiment; what the controllers meet there
    # is the real machine's departure from Table 1. The twin keeps the simulation's 30 N for it, so
    # that the experiment differs from paper-sim only by the sensor, the drive and the gains.
    Scenario("paper-experiment", "Table 5: nominal trajectory, d = 30 N, realistic encoder and drive, "
             "Table 3 gains (ASMCIG lambda 2000)",
             trajectory="nominal", disturbance_N=(30.0, 30.0), preset="experiment", profile="realistic"),
)}
"""Scenario name -> scenario."""

DEFAULT_SCENARIO = "paper-sim"
