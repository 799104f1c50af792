"""The feed drive as a Gymnasium environment: ``import twin.gym`` registers ``FeedDrive-v0`` (docs/gym.md).

An agent acts every ``frame_skip`` control periods (5: every 1 ms) with a force per axis [N], added
to a base controller's command (``base="asmcu"``, ``"cascade"``, any closed-loop controller) or, with
``base=None``, the whole command. The periods in between are the loop of ``python -m twin.run``
(twin.sim.loop.ClosedLoop, advanced one agent step at a time): the agent's force enters as a control
law written in Python (the base law's axis plus the action), so a zero action gives the run's
numbers to the last bit, and no second physics or controller loop exists for the environment.

Observation (per axis, SI units; float64): the measured tracking error e = x_r - x [m], its rate
x_r' - x' [m/s], the reference velocity [m/s] and acceleration [m/s^2] of the last control period.
Reward: minus the squared errors in units of ``error_scale_m`` and minus ``energy_weight`` times the
electrical power the drives draw [W], both averaged over the step's periods.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ModuleNotFoundError as exc:                   # the optional extra is not installed
    if exc.name != "gymnasium":
        raise
    raise ModuleNotFoundError("twin.gym needs gymnasium: pip install 'feed-drive-twin[gym]'", name=exc.name) from None

from control import CONTROLLERS, plugins
from control.base import AxisController, Controller
from twin.errors import ParameterError
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S
from twin.sim.energy import electrical_power_W
from twin.sim.loop import TRACKING_ERROR_BOUND_M, ClosedLoop
from twin.sim.metrics import MetricsSink
from twin.sim.result import RunReport, report_of
from twin.sim.rows import Sink
from twin.sim.simulation import RunConfig, Setup, build_controller, describe_run, prepare

ENV_ID = "FeedDrive-v0"

ERROR_RATE_BOUND_M_S = 2.0 * TRACKING_ERROR_BOUND_M / CONTROL_PERIOD_S
"""100 m/s: the most two successive errors within the loop's +-10 mm differ by, per period."""
VELOCITY_BOUND_M_S = 10.0
"""Reference velocities are observed within +-10 m/s (50 times the fastest named trajectory)."""
ACCELERATION_BOUND_M_S2 = 1000.0
"""Reference accelerations are observed within +-1000 m/s^2 (about 100 g: no drive here delivers it)."""
METRICS_BLOCK = 5000
"""Rows per block of the metrics: twin.sim.simulation.run's default ``block_steps``."""
FEATURES = ("error_m", "error_rate_m_s", "ref_vel_m_s", "ref_acc_m_s2")
"""The observation's quantities, per axis: axis k's are elements 4k .. 4k+3."""


class _Agent:
    """The action of the current step (one force per axis [N]), read by the axes every period."""

    def __init__(self, axes: int):
        self.force_N = np.zeros(axes)


class _AgentAxis(AxisController):
    """One axis's law: the base law's command (if any) plus the agent's force on this axis."""

    def __init__(self, base: AxisController | None, agent: _Agent, k: int):
        self.base, self.agent, self.k = base, agent, k
        self.signal_names = (*(base.signal_names if base is not None else ()), "action_N")

    def reset(self) -> None:
        if self.base is not None:
            self.base.reset()

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        action = float(self.agent.force_N[self.k])
        if self.base is None:
            return action
        return self.base.update(x_r, v_r, a_r, x, v) + action

    def signals(self) -> tuple[float, ...]:
        own = self.base.signals() if self.base is not None else ()
        return (*own, float(self.agent.force_N[self.k]))


class _StepRows(Sink):
    """Keeps the rows of the current agent step for the observation and the reward, and hands all
    rows on to the episode's metrics in blocks of METRICS_BLOCK: the blocks of ``twin.run``, so that
    the metrics' sums add the same numbers in the same order (and a step costs no metrics)."""

    def __init__(self, metrics: Sink):
        self.metrics = metrics

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        self.metrics.open(columns, info)
        self.rows: list[np.ndarray] = []
        self._pending = np.empty((METRICS_BLOCK, len(self.columns)))
        self._filled = 0

    def write(self, block: np.ndarray) -> None:
        self.rows.append(block.copy())            # the loop reuses ``block``
        while len(block):
            n = min(len(block), METRICS_BLOCK - self._filled)
            self._pending[self._filled:self._filled + n] = block[:n]
            self._filled, block = self._filled + n, block[n:]
            if self._filled == METRICS_BLOCK:
                self._flush()

    def _flush(self) -> None:
        if self._filled:
            self.metrics.write(self._pending[:self._filled])
            self._filled = 0

    def close(self, status: str) -> None:
        self._flush()
        self.metrics.close(status)

    def take(self) -> np.ndarray:
        """The rows since the last take (rows x columns; possibly none)."""
        rows = np.concatenate(self.rows) if self.rows else np.empty((0, len(self.columns)))
        self.rows = []
        return rows


class FeedDriveEnv(gym.Env):
    """Tracking a trajectory with the two-axis feed drive, a force correction per axis every step.

    Args:
        base: the controller whose command the action corrects (a name of control.CONTROLLERS or a
            plug-in, as ``--controller`` takes it: docs/controllers.md), or None: the action is the whole
            force command.
        trajectory: the episodes' trajectory: a name (twin.reference.trajectory.NAMED), a CSV path, or
            a sequence of them (each episode draws one with the environment's random generator);
            None: the scenario's.
        config: the rest of the run (scenario, model, profile, disturbance, preset, duration...) as
            for ``python -m twin.run``; its controller, trajectory and seed are the environment's.
        frame_skip: control periods (0.2 ms each) per agent step.
        error_scale_m: the error that costs 1 per axis and period in the reward.
        energy_weight: the reward's cost of 1 W of electrical power drawn [1/W].
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, base: str | None = "asmcu", trajectory: str | Sequence[str] | None = None,
                 config: RunConfig | None = None, frame_skip: int = 5, error_scale_m: float = 1e-6,
                 energy_weight: float = 1e-3):
        if base is not None and base not in CONTROLLERS:
            try:                # a plug-in (MODULE:CLASS, FILE.py:CLASS, an installed name) corrects as well
                plugins.load(base)
            except plugins.PluginError as exc:
                raise ParameterError(f"unknown base controller '{base}' (choose from {', '.join(CONTROLLERS)}, "
                                     f"a plug-in, or None): {exc}") from None
        if not (isinstance(frame_skip, int) and frame_skip >= 1):
            raise ParameterError(f"frame_skip must be a whole number of control periods >= 1, got {frame_skip!r}")
        if not (error_scale_m > 0.0 and math.isfinite(error_scale_m) and energy_weight >= 0.0):
            raise ParameterError("error_scale_m must be a positive length [m] and energy_weight >= 0 [1/W]")
        config = config or RunConfig()
        self.base, self.frame_skip = base, frame_skip
        self.error_scale_m, self.energy_weight = error_scale_m, energy_weight
        names = [trajectory] if isinstance(trajectory, str) or trajectory is None else list(trajectory)
        self.trajectories = names
        self.config = dataclasses.replace(config, controller=base or "asmcu")   # None: a closed-loop name for prepare
        first = self._prepare(names[0], config.seed)     # checked now: a bad name fails here, not at reset
        limits = np.array(first.drive.force_limits_N)
        self.action_space = spaces.Box(-limits, limits, dtype=np.float64)
        high = np.tile([TRACKING_ERROR_BOUND_M, ERROR_RATE_BOUND_M_S, VELOCITY_BOUND_M_S, ACCELERATION_BOUND_M_S2],
                       len(AXES))
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self._agent = _Agent(len(AXES))
        self._loop: ClosedLoop | None = None

    def _prepare(self, trajectory: str | None, seed: int) -> Setup:
        return prepare(dataclasses.replace(self.config, trajectory=trajectory, seed=seed))

    def _controller(self, setup: Setup) -> Controller:
        base = build_controller(setup) if self.base is not None else None
        axes = {axis: _AgentAxis(base.axes[axis] if base else None, self._agent, k) for k, axis in enumerate(AXES)}
        return Controller(self._controller_name(), axes)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: the trajectory of ``options["trajectory"]`` or one drawn from the
        environment's; the run's noise seeded from the environment's generator (``info["config"]``
        is the episode's RunConfig: with a base, ``python -m twin.run`` of it is the episode at zero
        action)."""
        super().reset(seed=seed)
        self.close()
        options = options or {}
        drawn = int(self.np_random.integers(len(self.trajectories)))     # drawn always: the same seed, the same noise
        trajectory = options.get("trajectory") or self.trajectories[drawn]
        setup = self._prepare(trajectory, int(self.np_random.integers(2**63)))
        self._setup = setup
        self._electrical = list(setup.plant.params)        # in AXES order
        self._metrics = MetricsSink(AXES, {p.name: p for p in setup.plant.params}, CONTROL_PERIOD_S)
        self._rows = _StepRows(self._metrics)
        self._agent.force_N[:] = 0.0
        info = {**describe_run(setup), "controller": self._controller_name()}
        self._loop = ClosedLoop([setup.plant], [self._controller(setup)], setup.drive, setup.sensor, setup.trajectory,
                                [setup.disturbance_N], [[self._rows]], [info],
                                CONTROL_PERIOD_S, block_steps=self.frame_skip)
        self._periods = round(setup.duration_s / CONTROL_PERIOD_S)
        self._run_info = info
        self._observation = self._at_rest(setup)
        return self._observation.copy(), {"config": setup.config, "time_s": 0.0}

    def _controller_name(self) -> str:
        return f"{self.base}+agent" if self.base else "agent"

    def _at_rest(self, setup: Setup) -> np.ndarray:
        """Before the first period: the reference at t = 0 against the plant at rest at home."""
        pos, vel, acc = (r[:, 0] for r in setup.trajectory.sample(np.zeros(1)))    # axes x times
        home = np.asarray(setup.plant.encoder_positions())
        return self._clip(np.column_stack([pos - home, vel, vel, acc]).ravel())

    def _clip(self, observation: np.ndarray) -> np.ndarray:
        return np.clip(observation, self.observation_space.low, self.observation_space.high)

    def step(self, action):
        """Run the next ``frame_skip`` periods with ``action`` [N per axis] (clipped to the drive's limits)."""
        if self._loop is None:
            raise RuntimeError(f"{ENV_ID}: call reset() before step() (and after an episode has ended)")
        force = np.asarray(action, dtype=float)
        if force.shape != self.action_space.shape or np.isnan(force).any():
            raise ValueError(f"{ENV_ID}: an action is {self.action_space.shape[0]} forces in N, not NaN; "
                             f"got {action!r}")     # a NaN cannot be clipped: it would be a divergence
        self._agent.force_N[:] = np.clip(force, self.action_space.low, self.action_space.high)
        loop = self._loop
        loop.advance(min(self.frame_skip, self._periods - loop.period))
        rows = self._rows.take()
        if len(rows):
            self._observation = self._observe(rows[-1])
        error_cost, energy_cost = self._costs(rows)
        terminated = bool(loop.variants["ended"][0] >= 0) or not loop.running
        truncated = not terminated and loop.period >= self._periods
        reward = -(error_cost + energy_cost)
        info = {"time_s": loop.period * CONTROL_PERIOD_S, "error_cost": error_cost, "energy_cost": energy_cost}
        if terminated or truncated:
            report = self._end()
            if report.signal is not None:   # Ctrl-C or SIGTERM during the episode, or as it ended: the caller's
                report.raise_if_interrupted()
            if terminated:
                reward -= self._lost_cost(loop.period)
            info.update(report=report, status=report.status, message=report.message)
        return self._observation.copy(), reward, terminated, truncated, info

    def _observe(self, row: np.ndarray) -> np.ndarray:
        index = self._rows.index
        out = []
        for axis in AXES:
            ref_vel = row[index[f"{axis}/ref/vel_m_s"]]
            out += [row[index[f"{axis}/error_m"]], ref_vel - row[index[f"{axis}/meas/vel_m_s"]], ref_vel,
                    row[index[f"{axis}/ref/acc_m_s2"]]]
        return self._clip(np.array(out))

    def _costs(self, rows: np.ndarray) -> tuple[float, float]:
        """The step's tracking cost (squared errors in error_scale_m) and energy cost (energy_weight
        times the electrical power drawn, regeneration not credited), each averaged over its periods."""
        if not len(rows):
            return 0.0, 0.0
        index = self._rows.index
        error = sum(np.mean((rows[:, index[f"{a}/error_m"]] / self.error_scale_m) ** 2) for a in AXES)
        power = sum(np.mean(np.maximum(electrical_power_W(p, rows[:, index[f"{a}/current_A"]],
                                                          rows[:, index[f"{a}/table/vel_m_s"]]), 0.0))
                    for a, p in zip(AXES, self._electrical))
        return float(error), float(self.energy_weight * power)

    def _lost_cost(self, period: int) -> float:
        """A lost episode pays its remaining steps as if every axis's error stayed at the loop's bound:
        ending an episode early never pays."""
        remaining = math.ceil(max(0, self._periods - period) / self.frame_skip)
        return remaining * len(AXES) * (TRACKING_ERROR_BOUND_M / self.error_scale_m) ** 2

    def _end(self) -> RunReport:
        result = self._loop.close()[0]
        self._loop = None
        return report_of(self._run_info, result, self._metrics)

    def close(self) -> None:
        """End an unfinished episode (its sinks closed as interrupted runs' are)."""
        if self._loop is not None:
            self._end()


def register() -> None:
    """Register FeedDrive-v0 with Gymnasium (once: importing twin.gym calls it)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="twin.gym:FeedDriveEnv")


register()
