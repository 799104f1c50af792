"""Many variants of one run stepped together: MuJoCo's batch for the physics, the laws on arrays.

A batch runs configurations that differ only in their variation (twin.variation: plant factors,
gain factors, disturbance) and otherwise share controller, scenario, model file, trajectory,
duration, profile and seed. Every control period:

1. the encoder measures all variants at once (control.ops.ARRAY: one array element per variant);
2. one controller, built on arrays (its gains arrays where a variant scales them), computes the
   force commands of every variant; the drive turns them into currents;
3. ``mujoco.batch.Batch`` advances every variant's physics on a thread pool, the per-variant
   model fields expanded from the variants' models;
4. each variant's rows go, block by block, to its own metrics (twin.metrics.MetricsSink).

The sensing, drive and control laws are the single run's code, and numpy's arithmetic is
exactly rounded as Python's is, so a variant of a batch gives bit for bit the metrics it gives
run alone (tests/test_batch.py). A variant whose simulation diverges stops there with its
metrics so far, as a single run does; the others go on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from types import SimpleNamespace

import mujoco
import mujoco.batch
import numpy as np

from control.ops import ARRAY
from twin.drive import Drive
from twin.errors import ParameterError, TwinError
from twin.loop import (
    SATURATION_LIMIT_S,
    RunResult,
    bound_violations,
    divergence_reason,
    saturation_message,
    signals_stop_the_loop,
    step_and_record,
)
from twin.metrics import MetricsSink
from twin.plant import AXES, CONTROL_PERIOD_S, REST_VELOCITY_M_S, FeedDrive, physics_substeps
from twin.recorder import run_columns
from twin.sensors import Encoder
from twin.simulation import RunConfig, Setup, build_controller, describe_run, prepare, report_of, vary
from twin.variation import PLANT_FACTORS, plant_fields


class BatchFeedDrive(FeedDrive):
    """The feed drive's read-outs and inputs for many variants: each per-axis value an array.

    Built from the variants' own plants (each compiled and varied as for a single run); their
    model fields that the variants change are expanded into the batch, per simulation.

    Args:
        plants: one plant per variant, all of the same model file.
        field_names: the model fields the variants change (twin.variation.plant_fields).
        nthread: threads of the batch (0: all cores).
    """

    def __init__(self, plants: Sequence[FeedDrive], field_names: Sequence[str], nthread: int = 0):
        base = plants[0]
        self.__dict__.update({k: v for k, v in base.__dict__.items() if k not in ("data", "params")})
        self.nsim = len(plants)
        self.batch = mujoco.batch.Batch(base.model, self.nsim, nthread)
        for name in field_names:
            expanded = self.batch.expand(name)
            for sim, plant in enumerate(plants):
                expanded[sim] = getattr(plant.model, name)
        if field_names:
            self.batch.set_const()
        # Transposed views (field x variant), so that FeedDrive's read-outs index them as they
        # index MjData's vectors and get one array per joint.
        self.data = SimpleNamespace(qpos=self.batch.bind("qpos").T, qvel=self.batch.bind("qvel").T,
                                    ctrl=self.batch.bind("ctrl").T, qfrc_applied=self.batch.bind("qfrc_applied").T)
        self.active: np.ndarray | None = None
        """The variants still stepped (None: all)."""

    def reset(self) -> None:
        self.batch.reset(keyframe=self.home_keyframe())     # -1 (none): the model's defaults, as FeedDrive
        self.active = None

    # The read-outs of raw state are views of the live batch: copy them, as MjData's element
    # reads are copies.
    def table_positions(self) -> list[np.ndarray]:
        return [p.copy() for p in super().table_positions()]

    def table_velocities(self) -> list[np.ndarray]:
        return [v.copy() for v in super().table_velocities()]

    def rotor_angles(self) -> list[np.ndarray]:
        return [a.copy() for a in super().rotor_angles()]

    @staticmethod
    def _at_rest_zero(v: np.ndarray) -> np.ndarray:
        return np.where(np.abs(v) >= REST_VELOCITY_M_S, v, 0.0)

    def step(self, nstep: int) -> None:
        self.batch.step(ids=self.active, nstep=nstep)

    def stop(self, sims: np.ndarray) -> None:
        """Stop stepping the variants ``sims`` (diverged), and return them to a finite state."""
        self.batch.reset(ids=sims)
        running = np.arange(self.nsim) if self.active is None else self.active
        self.active = np.setdiff1d(running, sims)

    def warnings(self) -> list[str]:
        return []   # the batch raises for a failing simulation; bounds catch the rest


def _shared(configs: Sequence[RunConfig]) -> RunConfig:
    """The configuration every variant shares (raises ParameterError if they differ otherwise)."""
    base = dataclasses.replace(configs[0], variation=())
    for config in configs[1:]:
        if dataclasses.replace(config, variation=()) != base:
            raise ParameterError("a batch runs variants of one configuration: only their variation may differ")
    return base


def run_batch(configs: Sequence[RunConfig], nthread: int = 0, batch_size: int = 256, block_steps: int = 5000,
              progress: Callable[[int], None] | None = None) -> list[tuple[RunResult, dict]]:
    """Simulate the variants ``configs`` together; return each one's result and metrics report.

    Every variant is checked before anything runs; they are then prepared and simulated
    ``batch_size`` at a time (one mujoco.batch.Batch each), so memory grows with the batch size,
    not with the number of variants.

    Args:
        configs: configurations differing only in ``variation``.
        nthread: threads stepping the physics (0: all cores).
        batch_size: most variants simulated at once.
        block_steps: control periods per block of rows.
        progress: called with the number of variants finished after each batch.

    Returns:
        (RunResult, report) per config, in order, as twin.simulation.run returns them; after an
        interrupt (SIGINT, SIGTERM) the variants not yet started are left out.
    """
    if not configs:
        return []
    config = _shared(configs)
    base = prepare(config)
    for index, c in enumerate(configs):     # all checked first, then let go: memory is one chunk's
        _checked_variant(base, c.variation, index)
    out: list[tuple[RunResult, dict]] = []
    for start in range(0, len(configs), batch_size):
        chunk = [vary(base, c.variation) for c in configs[start:start + batch_size]]
        shared = prepare(config, ARRAY)    # the sensor and drive on arrays, freshly seeded as each variant's
        results = _run_chunk(shared, chunk, nthread, block_steps)
        out += results
        if progress is not None:
            progress(len(out))
        if any(r.status == "interrupted" for r, _ in results):
            break
    return out


def _checked_variant(base: Setup, variation: Sequence[tuple[str, float]], index: int) -> None:
    """Raise the variant's own error, naming it, if ``variation`` cannot run."""
    try:
        vary(base, variation)
    except TwinError as exc:
        where = ", ".join(f"{name}={value:.6g}" for name, value in variation)
        raise type(exc)(f"variant {index} ({where}): {exc}") from None


def _run_chunk(shared: Setup, setups: Sequence[Setup], nthread: int,
               block_steps: int) -> list[tuple[RunResult, dict]]:
    fields = sorted({name for s in setups for name in plant_fields(
        s.plant.model, {k: v for k, v in s.config.variation if k in PLANT_FACTORS})})
    plant = BatchFeedDrive([s.plant for s in setups], fields, nthread)
    controller = build_controller(_with_gain_arrays(shared, setups), ARRAY)
    metrics = [MetricsSink(AXES, {p.name: p for p in s.plant.params}, CONTROL_PERIOD_S) for s in setups]
    disturbance = np.array([s.disturbance_N for s in setups])
    infos = [describe_run(s) for s in setups]
    results = _loop(plant, controller, shared.drive, shared.sensor, shared, disturbance, metrics, infos, block_steps)
    return [(r, report_of(info, r, m)) for info, r, m in zip(infos, results, metrics)]


def _with_gain_arrays(shared: Setup, setups: Sequence[Setup]) -> Setup:
    """``shared`` with the preset's gains and the open constants as arrays over the variants (floats
    where all agree)."""
    rows = {axis: [s.params.presets[s.preset][axis] for s in setups] for axis in AXES}

    def stacked(records):
        values = {}
        for f in dataclasses.fields(records[0]):
            column = np.array([getattr(r, f.name) for r in records])
            values[f.name] = float(column[0]) if (column == column[0]).all() else column
        return dataclasses.replace(records[0], **values)

    presets = {**shared.params.presets, shared.preset: {axis: stacked(g) for axis, g in rows.items()}}
    smc = stacked([s.params.smc for s in setups]) if shared.params.smc is not None else None
    return dataclasses.replace(shared, params=dataclasses.replace(shared.params, presets=presets, smc=smc))


def _loop(plant: BatchFeedDrive, controller, drive: Drive, sensor: Encoder, setup: Setup, disturbance: np.ndarray,
          metrics: Sequence[MetricsSink], infos: Sequence[dict], block_steps: int) -> list[RunResult]:
    """twin.loop.run_closed_loop over the variants at once (see the module docstring)."""
    period_s, nsim = CONTROL_PERIOD_S, plant.nsim
    nsub = physics_substeps(plant.timestep_s, period_s)
    n_steps = round(setup.duration_s / period_s)
    columns = run_columns(AXES, controller.signal_names)
    plant.reset()
    controller.reset()
    drive.reset()
    sensor.reset()
    plant.set_disturbance(list(disturbance.T))
    for sink, info in zip(metrics, infos):
        sink.open(columns, dict(info))

    block = np.empty((nsim, block_steps, len(columns)))    # each variant's rows, laid out as a single run's
    ended = np.full(nsim, n_steps)             # the period at which a variant stopped (n_steps: it did not)
    messages = [""] * nsim
    limits = [lim * (1.0 - 1e-9) for lim in drive.current_limits_A]
    saturated = np.zeros((len(limits), nsim), dtype=int)
    saturation_steps = round(SATURATION_LIMIT_S / period_s)
    stop: list[str] = []
    done = 0                                   # periods simulated and recorded

    def end(step: int, sims: np.ndarray, why: Sequence[str]) -> None:
        ended[sims] = step
        for sim, message in zip(sims, why):
            messages[sim] = message
        plant.stop(sims)

    with signals_stop_the_loop(stop), np.errstate(all="ignore"):
        try:
            for start in range(0, n_steps, block_steps):
                nb = min(block_steps, n_steps - start)
                t = (start + np.arange(nb)) * period_s
                ref_pos, ref_vel, ref_acc = (r.T.tolist() for r in setup.trajectory.sample(t))
                rows = 0
                for j in range(nb):
                    if stop or (ended < n_steps).all():
                        break
                    x_r, v_r, a_r = ref_pos[j], ref_vel[j], ref_acc[j]
                    pos, vel = sensor.measure(plant)
                    u = controller.update(x_r, v_r, a_r, pos, vel)
                    lost = np.flatnonzero(bound_violations(pos, x_r, u) & (ended == n_steps))
                    if lost.size:
                        end(start + j, lost, [f"simulation diverged at t = {t[j]:.4f} s: " + divergence_reason(
                            [p[s] for p in pos], x_r, [f[s] for f in u]) for s in lost])
                    current = drive.apply(u, plant)
                    for k, (c, lim) in enumerate(zip(current, limits)):
                        saturated[k] = np.where(np.abs(c) < lim, 0, saturated[k] + 1)
                    held = np.flatnonzero((saturated.max(axis=0) >= saturation_steps) & (ended == n_steps))
                    if held.size:
                        end(start + j, held, [saturation_message(t[j], int(saturated[:, s].argmax()),
                                                                 drive.current_limits_A) for s in held])
                    row = step_and_record(plant, nsub, period_s, t[j], x_r, v_r, a_r, pos, vel, u, current, controller)
                    block[:, j] = np.array(np.broadcast_arrays(*row)).T
                    rows += 1
                for sim, sink in enumerate(metrics):      # each variant's rows up to where it stopped
                    mine = min(rows, ended[sim] - start)
                    if mine > 0:
                        sink.write(block[sim, :mine])
                done = start + rows
                if stop or (ended < n_steps).all():
                    break
        finally:
            results = []
            for sim, sink in enumerate(metrics):
                if ended[sim] < n_steps:
                    result = RunResult("diverged", int(ended[sim]), messages[sim])
                elif stop:
                    result = RunResult("interrupted", done, f"interrupted by {stop[0]} at t = {done * period_s:.4f} s",
                                       stop[0])
                else:
                    result = RunResult("ok", done)
                sink.close(result.status)
                results.append(result)
    return results
