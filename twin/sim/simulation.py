"""One simulated run, from a configuration to its metrics: what the CLI and the scripts call."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from control import DEFAULT_PARAMS_FILE, Controller, ControlParams, PluginError, make_controller
from control.open_loop import NAME as OPEN_LOOP
from control.open_loop import open_loop
from control.plugins import PluginController
from control.registry import gains_of
from control.smc import SMCConstants, SMCGains
from twin.errors import ParameterError, SimulationError
from twin.plant.drive import Drive
from twin.plant.factors import (
    CONSTANT_PREFIX,
    DISTURBANCE,
    GAIN_PREFIX,
    PLANT_FACTORS,
    apply_plant_factors,
    check_values,
    gain_names,
    scale_constants,
    scale_gains,
)
from twin.plant.feed_drive import AXES, DEFAULT_MODEL, FeedDrive
from twin.plant.noise import child_generators
from twin.plant.profiles import PROFILES, Profile
from twin.plant.sensors import Encoder
from twin.reference.excitation import Excitation, load_excitation
from twin.reference.scenarios import DEFAULT_SCENARIO, SCENARIOS, Scenario
from twin.reference.trajectory import (
    Trajectory,
    check_feasible,
    check_starts_at,
    check_within_travel,
    get_trajectory,
    hold,
)
from twin.sim.loop import CONTROL_PERIOD_S, run_closed_loop
from twin.sim.metrics import MetricsSink
from twin.sim.parallel import map_processes
from twin.sim.params import load_params
from twin.sim.result import RunReport, report_of
from twin.sim.rows import MemorySink, Sink

MAX_DURATION_S = 1e6
"""Longest simulated run [s] (11.6 days at 5 kHz: beyond it a run is a typo, not a soak)."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run; the same config and seed give the same numbers.

    The scenario supplies the trajectory, disturbance and gain preset; a field left at None
    takes the scenario's value.

    Attributes:
        controller: controller name (see control.CONTROLLERS), or a plug-in's (control.plugins:
            ``MODULE:CLASS``, ``path/to/file.py:CLASS`` or an installed entry point's name).
        scenario: scenario name (see twin.reference.scenarios.SCENARIOS).
        model: MJCF file of the plant.
        trajectory: a named trajectory or a CSV path.
        duration_s: simulated time [s]; None runs the trajectory's own duration.
        disturbance_N: external disturbance d per axis [N], eq. (3) sign.
        preset: gain table of the sliding-mode controllers (``sim``, ``experiment``).
        reference_input: reading of the reference model's input (``nominal``, ``literal``).
        switching_factor: reading of eq. (20)'s switching gain (3 or 1).
        profile: measurement and drive profile (``ideal``, ``realistic``).
        delay_steps: computation delay in control periods, overriding the profile's (0 or 1).
        seed: seed of every random source of the run.
        params: controller parameter file; None uses the shipped control/params.toml.
        variation: (name, value) pairs of twin.plant.factors: plant factors on the MJCF's values,
            ``gain.<name>`` factors on the preset's gains, ``disturbance_N`` (what a sweep varies).
        excitation: the current profile (CSV ``t,i1,i2``, twin.reference.excitation) of the ``open-loop``
            controller, which needs one and is the only one to take one. Its run holds the
            reference at home unless a trajectory is given, lasts the excitation's last time unless
            a duration is given, and has no disturbance unless one is given.
    """

    controller: str = "asmcu"
    scenario: str = DEFAULT_SCENARIO
    model: Path = DEFAULT_MODEL
    trajectory: str | None = None
    duration_s: float | None = None
    disturbance_N: tuple[float, ...] | None = None
    preset: str | None = None
    reference_input: str | None = None
    switching_factor: float | None = None
    profile: str | None = None
    delay_steps: int | None = None
    seed: int = 0
    params: Path | None = None
    variation: tuple[tuple[str, float], ...] = ()
    excitation: Path | None = None


@dataclass
class Setup:
    """The parts of a run, built and checked before anything is simulated."""

    config: RunConfig
    scenario: Scenario
    plant: FeedDrive
    params: ControlParams
    params_path: Path
    preset: str
    trajectory: Trajectory
    disturbance_N: tuple[float, ...]
    profile: Profile
    drive: Drive
    sensor: Encoder
    duration_s: float
    excitation: Excitation | None = None


def _check_types(config: RunConfig) -> None:
    """Refuse field values of the wrong kind (a RunConfig built in Python gets no argparse): a seed that
    is not a non-negative integer, a duration or a force that is not a finite number (ParameterError)."""
    if isinstance(config.seed, bool) or not isinstance(config.seed, numbers.Integral) or config.seed < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {config.seed!r}")
    for name, values in (("duration_s", () if config.duration_s is None else (config.duration_s,)),
                         ("disturbance_N", config.disturbance_N or ())):
        if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            raise ParameterError(f"{name} must be finite numbers (s, N), got {getattr(config, name)!r}")
    if config.delay_steps not in (None, 0, 1):
        raise ParameterError(f"delay_steps must be 0 or 1, got {config.delay_steps!r}")


def prepare(config: RunConfig) -> Setup:
    """Load and check the model, parameters and trajectory of ``config`` (raises TwinError)."""
    _check_types(config)
    if config.scenario not in SCENARIOS:
        raise ParameterError(f"unknown scenario '{config.scenario}' (choose from {', '.join(SCENARIOS)})")
    scenario = SCENARIOS[config.scenario]
    open_loop_run = config.controller == OPEN_LOOP
    if open_loop_run != (config.excitation is not None):
        raise ParameterError(f"the {OPEN_LOOP} controller needs an excitation file (--excitation FILE.csv)"
                             if open_loop_run else
                             f"an excitation file drives the axes open loop: it needs the {OPEN_LOOP} controller "
                             f"(--controller {OPEN_LOOP}), not {config.controller}")
    plant = FeedDrive(config.model)
    excitation = (load_excitation(config.excitation, [p.current_limit_A for p in plant.params])
                  if open_loop_run else None)
    params = load_params(config.params)
    readings = {k: v for k, v in (("reference_input", config.reference_input),
                                  ("switching_factor", config.switching_factor)) if v is not None}
    if readings:
        params = dataclasses.replace(params, readings=dataclasses.replace(params.readings, **readings))
    preset = config.preset or scenario.preset
    if preset not in params.presets:
        raise ParameterError(f"unknown gain preset '{preset}' (the parameter file has {', '.join(params.presets)})")
    if excitation is not None and config.trajectory is None:     # open loop: the errors are displacements
        trajectory = hold("home", plant.encoder_positions(), excitation.duration_s)
    else:
        trajectory = get_trajectory(config.trajectory or scenario.trajectory)
    check_within_travel(trajectory, [p.travel_m for p in plant.params])
    check_starts_at(trajectory, plant.encoder_positions())
    default_duration = excitation.duration_s if excitation is not None else trajectory.duration_s
    duration = default_duration if config.duration_s is None else config.duration_s
    if not (math.isfinite(duration) and CONTROL_PERIOD_S <= duration <= MAX_DURATION_S):
        raise ParameterError(f"duration must be between one control period ({CONTROL_PERIOD_S * 1e3:g} ms) and "
                             f"{MAX_DURATION_S:g} s, got {duration!r} s")
    default_disturbance = (0.0,) * len(AXES) if excitation is not None else scenario.disturbance_N
    disturbance = default_disturbance if config.disturbance_N is None else tuple(config.disturbance_N)
    if len(disturbance) != len(AXES) or not all(math.isfinite(d) for d in disturbance):
        raise ParameterError(f"disturbance must be {len(AXES)} finite forces in N, got {disturbance!r}")
    profile_name = config.profile or scenario.profile
    if profile_name not in PROFILES:
        raise ParameterError(f"unknown profile '{profile_name}' (choose from {', '.join(PROFILES)})")
    profile = PROFILES[profile_name]
    if config.delay_steps is not None:
        if config.delay_steps not in (0, 1):
            raise ParameterError(f"computation delay must be 0 or 1 control periods, got {config.delay_steps!r}")
        profile = dataclasses.replace(profile, drive=dataclasses.replace(profile.drive, delay_steps=config.delay_steps))
    if plant.current_loop_in_model and profile.drive.current_loop_hz:
        # The model's motors carry the current loop (the machine model): the drive adds no second one.
        profile = dataclasses.replace(profile, drive=dataclasses.replace(profile.drive, current_loop_hz=0.0))
    sensor_rng, drive_rng = child_generators(config.seed, 2)
    drive = Drive([params.plant[axis].Kmu for axis in AXES], [p.current_limit_A for p in plant.params],
                  profile.drive, CONTROL_PERIOD_S, drive_rng)
    sensor = Encoder(profile.sensing, [p.lead_m for p in plant.params], CONTROL_PERIOD_S, sensor_rng)
    base = Setup(dataclasses.replace(config, variation=()), scenario, plant, params,
                 config.params or DEFAULT_PARAMS_FILE, preset, trajectory, disturbance, profile, drive, sensor,
                 duration, excitation)
    return vary(base, config.variation)


def vary(setup: Setup, variation: Sequence[tuple[str, float]]) -> Setup:
    """``setup`` (without a variation) with ``variation`` applied: twin.plant.factors's plant factors on a
    copy of its model, gain factors on its preset, constant factors on the open constants, the
    disturbance; checked (raises TwinError)."""
    values = dict(variation)
    check_values(values, gain_names(SMCGains), gain_names(SMCConstants))
    plant, params, disturbance = setup.plant, setup.params, setup.disturbance_N
    plant_factors = {k: v for k, v in values.items() if k in PLANT_FACTORS}
    if plant_factors:
        plant = plant.copy()
        apply_plant_factors(plant.model, plant_factors)
        plant.model_changed()
    if any(k.startswith(GAIN_PREFIX) for k in values):
        used = gains_of(setup.config.controller)
        if not used:
            raise ParameterError("gain variations scale the sliding-mode controllers' Table 2/3 gains; "
                                 f"the controller {setup.config.controller} has none")
        unused = [k for k in values if k.startswith(GAIN_PREFIX) and k[len(GAIN_PREFIX):] not in used]
        if unused:
            raise ParameterError(f"{setup.config.controller} does not use {', '.join(unused)} (it uses "
                                 f"{', '.join(GAIN_PREFIX + g for g in sorted(used))})")
        params = dataclasses.replace(params, presets={**params.presets, setup.preset: {
            axis: scale_gains(gains, values) for axis, gains in params.presets[setup.preset].items()}})
    if any(k.startswith(CONSTANT_PREFIX) for k in values):
        if not gains_of(setup.config.controller):
            raise ParameterError("constant variations scale the sliding-mode controllers' open constants; "
                                 f"the controller {setup.config.controller} has none")
        params = dataclasses.replace(params, smc=scale_constants(params.smc, values))
    if DISTURBANCE in values:
        disturbance = (values[DISTURBANCE],) * len(AXES)
    check_feasible(setup.trajectory, plant.params, disturbance)
    return dataclasses.replace(setup, config=dataclasses.replace(setup.config, variation=tuple(variation)),
                               plant=plant, params=params, disturbance_N=disturbance)


def describe_run(setup: Setup, controller: Controller | None = None) -> dict:
    """The run's identity, as written at the top of the metrics JSON and the recordings: ``controller``
    names the controller that runs (default: the one ``setup.config`` names); a plug-in's class, file,
    sha256 and parameters are added under ``controller_plugin``."""
    c = setup.config
    excitation = ({"excitation": {"path": str(setup.excitation.path), "sha256": setup.excitation.sha256}}
                  if setup.excitation is not None else {})
    plugin = ({"controller_plugin": controller.plugin.describe()} if isinstance(controller, PluginController)
              else {})
    return {
        "controller": controller.name if controller is not None else c.controller,
        **plugin,
        "scenario": setup.scenario.name,
        "trajectory": setup.trajectory.name,
        "duration_s": setup.duration_s,
        "seed": c.seed,
        "variation": dict(c.variation),
        "disturbance_N": list(setup.disturbance_N),
        "preset": setup.preset,
        "readings": dataclasses.asdict(setup.params.readings),
        "profile": setup.profile.name,
        "delay_steps": setup.profile.drive.delay_steps,
        "control_period_s": CONTROL_PERIOD_S,
        "timestep_s": setup.plant.timestep_s,
        "model": {"path": str(setup.plant.path), "sha256": setup.plant.sha256},
        "params": {"path": str(setup.params_path),
                   "sha256": hashlib.sha256(setup.params_path.read_bytes()).hexdigest()},
        **excitation,
    }


def build_controller(setup: Setup) -> Controller:
    """The controller ``setup.config`` names, with the run's parameters, preset and drive limits
    (the open-loop one with the run's excitation; it runs alone, not in a batch)."""
    if setup.config.controller == OPEN_LOOP:
        if setup.excitation is None:
            raise ParameterError(f"the {OPEN_LOOP} controller runs a single simulation with its --excitation "
                                 "(twin.run), not a batch or a sweep")
        currents = setup.excitation.currents_A
        return open_loop(setup.excitation.t_s.tolist(), {axis: currents[:, k].tolist() for k, axis in enumerate(AXES)},
                         setup.params.plant, CONTROL_PERIOD_S)
    try:
        controller = make_controller(setup.config.controller, setup.params, CONTROL_PERIOD_S,
                                     dict(zip(AXES, setup.drive.force_limits_N)), setup.preset)
        if isinstance(controller, PluginController):
            controller.check(setup.plant.encoder_positions())
    except PluginError as exc:
        raise ParameterError(str(exc)) from None
    return controller


def run(setup: Setup, sinks: Sequence[Sink] = (), controller: Controller | None = None,
        block_steps: int = 5000, keep_series: bool = False) -> RunReport:
    """Simulate ``setup``; return how it ended and what it measured (``.to_json()``: the metrics JSON).

    Args:
        setup: the prepared run.
        sinks: recorders that receive the rows (the metrics are always accumulated).
        controller: the controller to use (default: built from the setup).
        block_steps: rows per block handed to the sinks.
        keep_series: keep every recorded column in the report (``series``: name -> array over the run).
    """
    controller = controller or build_controller(setup)
    info = describe_run(setup, controller)
    metrics = MetricsSink(AXES, {p.name: p for p in setup.plant.params}, CONTROL_PERIOD_S)
    memory = MemorySink() if keep_series else None
    result = run_closed_loop(setup.plant, controller, setup.drive, setup.sensor, setup.trajectory,
                             setup.duration_s, setup.disturbance_N, [metrics, *sinks, *([memory] if memory else [])],
                             info, block_steps=block_steps)
    report = report_of(info, result, metrics)
    if getattr(controller, "failure", ""):     # a plug-in that raised: its error, not the NaN it was turned into
        report = dataclasses.replace(report, message=controller.failure)
    if memory is None:
        return report
    return dataclasses.replace(report, series={name: memory[name] for name in memory.columns})


def _report(config: RunConfig) -> RunReport:
    report = run(prepare(config))
    report.raise_if_interrupted()
    if not report.ok:
        raise SimulationError(f"{config.controller}: {report.message}")
    return report


def compile_ahead(configs: Sequence[RunConfig]) -> None:
    """Load the compiled control period of every controller of ``configs`` in this process (with a
    cold cache: compile it, once) before a process pool forks: the workers inherit it instead of
    each compiling it, and each announcing it."""
    for name in dict.fromkeys(c.controller for c in configs):
        config = next(c for c in configs if c.controller == name)
        run(prepare(dataclasses.replace(config, duration_s=CONTROL_PERIOD_S, variation=()))).raise_if_interrupted()


def run_many(configs: Sequence[RunConfig], processes: int | None = None) -> list[RunReport]:
    """Run independent configurations on all cores (one process each); reports in input order."""
    processes = processes or os.cpu_count() or 1
    if processes > 1 and len(configs) > 1:
        compile_ahead(configs)
    return map_processes(_report, configs, processes)
