"""Many variants of one run stepped together, in the single run's loop (twin.sim.loop.run_variants).

A batch runs configurations that differ only in their variation (twin.plant.factors: plant factors,
gain factors, constants, disturbance) and otherwise share controller, scenario, model file,
trajectory, duration, profile and seed. Each variant is prepared as a single run is (its own
compiled model and data, its own controller gains); the loop then runs their compiled periods
together, a group of variants per thread, and each variant's rows go, block by block, to its own
metrics (twin.sim.metrics.MetricsSink). A variant of a batch therefore gives bit for bit the metrics
it gives run alone (tests/test_batch.py). A variant whose simulation diverges, or that MuJoCo
warns about, stops there with its metrics so far, as a single run does; the others go on.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence

from twin.errors import ParameterError, TwinError
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S
from twin.sim.loop import run_variants
from twin.sim.metrics import MetricsSink
from twin.sim.result import RunReport, report_of
from twin.sim.rows import Sink
from twin.sim.simulation import RunConfig, Setup, build_controller, describe_run, prepare, vary


def _shared(configs: Sequence[RunConfig]) -> RunConfig:
    """The configuration every variant shares (raises ParameterError if they differ otherwise)."""
    base = dataclasses.replace(configs[0], variation=())
    for config in configs[1:]:
        if dataclasses.replace(config, variation=()) != base:
            raise ParameterError("a batch runs variants of one configuration: only their variation may differ")
    return base


def run_batch(configs: Sequence[RunConfig], nthread: int = 0, batch_size: int = 256, block_steps: int = 5000,
              progress: Callable[[int], None] | None = None,
              sinks: Callable[[int], Sequence[Sink]] | None = None, first_index: int = 0) -> list[RunReport]:
    """Simulate the variants ``configs`` together; return each one's result and metrics report.

    The variants are prepared, checked and simulated ``batch_size`` at a time (one loop each), so
    memory grows with the batch size, not with the number of variants, and the first batch starts at
    once (checking 100 000 variants takes minutes: :func:`check_variants` checks some up front).

    Args:
        configs: configurations differing only in ``variation``.
        nthread: threads stepping the physics (0: all cores).
        batch_size: most variants simulated at once.
        block_steps: control periods per block of rows.
        progress: called with the number of variants finished: 0 once the shared setup is loaded,
            then after each batch.
        sinks: more sinks for the variant of a given index (e.g. a MemorySink to keep its rows);
            by default a variant's rows only go to its metrics.
        first_index: the index of ``configs[0]`` in the caller's numbering (a sweep's chunk), for the
            error naming a variant that cannot run.

    Returns:
        The RunReport of each config, in order, as twin.sim.simulation.run returns it; after an
        interrupt (SIGINT, SIGTERM) the variants not yet started are left out.

    Raises:
        TwinError: naming the first variant of a batch that cannot run (before that batch runs; the
            batches before it have run).
    """
    if not configs:
        return []
    config = _shared(configs)
    base = prepare(config)
    if progress is not None:
        progress(0)                         # the shared setup loads: say so before the first batch
    out: list[RunReport] = []
    for start in range(0, len(configs), batch_size):
        chunk = [_checked_variant(base, c.variation, first_index + start + k)
                 for k, c in enumerate(configs[start:start + batch_size])]
        extra = [list(sinks(start + i)) if sinks else [] for i in range(len(chunk))]
        results = _run_chunk(base, chunk, nthread or os.cpu_count() or 1, block_steps, extra)
        out += results
        if progress is not None:
            progress(len(out))
        if any(r.status == "interrupted" for r in results):
            break
    return out


def run_chunk(chunk: tuple[int, Sequence[RunConfig]], nthread: int = 1) -> list[RunReport]:
    """A chunk ``(index of its first variant, configs)`` of a larger sweep run as one batch (a cluster's task)."""
    first, configs = chunk
    return run_batch(configs, nthread, batch_size=max(1, len(configs)), first_index=first)


def check_variants(configs: Mapping[int, RunConfig]) -> None:
    """Check the variants ``{index: config}`` of one batch as run_batch would before running them (raises
    the TwinError naming the first that cannot run): about 2.5 ms a variant that copies the model."""
    if not configs:
        return
    base = prepare(_shared(list(configs.values())))
    for index, config in configs.items():
        _checked_variant(base, config.variation, index)


def _checked_variant(base: Setup, variation: Sequence[tuple[str, float]], index: int) -> Setup:
    """The setup of ``variation``; raises the variant's own error, naming it, if it cannot run."""
    try:
        return vary(base, variation)
    except TwinError as exc:
        where = ", ".join(f"{name}={value:.6g}" for name, value in variation)
        raise type(exc)(f"variant {index} ({where}): {exc}") from None


def _run_chunk(base: Setup, setups: Sequence[Setup], nthread: int, block_steps: int,
               extra_sinks: Sequence[list[Sink]]) -> list[RunReport]:
    # Variants that do not change the model share the base plant: each gets its own state.
    plants, seen = [], set()
    for s in setups:
        plants.append(s.plant.copy() if id(s.plant) in seen else s.plant)
        seen.add(id(s.plant))
    metrics = [MetricsSink(AXES, {p.name: p for p in s.plant.params}, CONTROL_PERIOD_S) for s in setups]
    infos = [describe_run(s) for s in setups]
    results = run_variants(plants, [build_controller(s) for s in setups], base.drive, base.sensor, base.trajectory,
                           base.duration_s, [s.disturbance_N for s in setups],
                           [[m, *extra] for m, extra in zip(metrics, extra_sinks)], infos,
                           CONTROL_PERIOD_S, block_steps, threads=nthread)
    return [report_of(info, r, m) for info, r, m in zip(infos, results, metrics)]
