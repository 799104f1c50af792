"""Batched variants (twin.sim.batch) are the single runs they stand for, bit for bit."""

from __future__ import annotations

import dataclasses

import pytest
from helpers import model_variant

from twin.errors import ParameterError
from twin.sim.batch import run_batch
from twin.sim.result import RunReport
from twin.sim.simulation import RunConfig, prepare, run

VARIATIONS = [
    (),
    (("inertia", 0.9),),
    (("inertia", 1.1), ("friction", 1.3)),
    (("damping", 0.7), ("disturbance_N", 10.0)),
    (("gain.k", 2.0), ("gain.gamma", 0.5)),
]


def _alone(config: RunConfig) -> RunReport:
    return run(prepare(config))


@pytest.mark.parametrize(("controller", "scenario"), [("asmcu", "paper-sim"), ("asmcig", "paper-experiment"),
                                                      ("cascade", "paper-experiment")])
def test_a_batched_variant_gives_the_metrics_of_its_single_run_bitwise(controller, scenario):
    variations = [v for v in VARIATIONS if controller != "cascade" or not any(k.startswith("gain.") for k, _ in v)]
    configs = [RunConfig(controller=controller, scenario=scenario, duration_s=0.3, variation=v) for v in variations]
    batched = run_batch(configs, nthread=2)
    for config, report in zip(configs, batched):
        assert report.ok
        assert report == _alone(config)     # every metric, exactly
    # and the variants do differ from each other
    assert len({r.axes["x1"].mean_abs_error_m for r in batched}) == len(configs)


def test_batches_of_a_few_variants_each_still_match_the_single_runs():
    """Each batch re-seeds the noise of the realistic profile, as each single run does."""
    configs = [RunConfig(controller="asmcu", scenario="paper-experiment", duration_s=0.2,
                         variation=(("inertia", m),)) for m in (0.9, 1.0, 1.1)]
    batched = run_batch(configs, nthread=1, batch_size=2)
    assert batched == [_alone(c) for c in configs]


def test_a_diverging_variant_stops_alone_with_the_single_runs_status():
    configs = [RunConfig(controller="asmcu", duration_s=0.3, variation=v)
               for v in ((("gain.lambda", 1.0),), (("gain.lambda", 1000.0),), (("gain.lambda", 2.0),))]
    batched = run_batch(configs)
    single = [run(prepare(c)) for c in configs]
    assert [r.status for r in batched] == ["ok", "diverged", "ok"]
    assert batched == single        # status, periods, message and every metric


def test_a_carriage_mass_factor_is_the_plant_of_the_mjcf_with_that_mass(tmp_path):
    """Scaling the carriage masses is what a user gets by editing them in the MJCF."""
    def heavier(root):
        for body in root.iter("body"):
            if body.get("name") in ("carriage1", "carriage2"):
                inertial = body.find("inertial")
                inertial.set("mass", repr(float(inertial.get("mass")) * 1.25))
                inertia = (repr(float(v) * 1.25) for v in inertial.get("diaginertia").split())
                inertial.set("diaginertia", " ".join(inertia))
    edited = model_variant(tmp_path, heavier)
    by_factor = _alone(RunConfig(duration_s=0.3, variation=(("carriage_mass", 1.25),)))
    by_file = _alone(RunConfig(duration_s=0.3, model=edited))
    for axis in ("x1", "x2"):
        assert dataclasses.asdict(by_factor.axes[axis]) == pytest.approx(dataclasses.asdict(by_file.axes[axis]),
                                                                        rel=1e-12)


def test_a_batch_only_varies_the_variation():
    with pytest.raises(ParameterError, match="only their variation"):
        run_batch([RunConfig(duration_s=0.1), RunConfig(duration_s=0.2)])


def test_a_variant_that_mujoco_warns_about_stops_as_its_single_run_does(tmp_path):
    """Each variant's MuJoCo warnings are its own (one thread's flag per group of variants): a batch on
    2 threads gives each variant the status, periods and message of its single run."""
    from helpers import set_attributes
    model = model_variant(tmp_path, set_attributes("key", "home", qvel="0 1e200 0 0"))
    configs = [RunConfig(model=model, duration_s=0.1, variation=v) for v in ((), (("disturbance_N", 10.0),))]
    for result, config in zip(run_batch(configs, nthread=2), configs):
        alone = run(prepare(config))
        assert result.status == alone.status == "diverged"
        assert (result.periods, result.message) == (alone.periods, alone.message.split(" (")[0])
        assert "MuJoCo warning mjWARN_BADQVEL" in result.message and result.periods == 0


def test_a_chunk_of_a_sweep_names_its_variant_that_cannot_run_by_its_index_in_the_sweep():
    """Variants are checked in their chunk (twin.sweep checks only some up front): the error names the
    variant by its place in the whole sweep."""
    from twin.errors import TwinError
    from twin.sim.batch import run_chunk
    configs = [RunConfig(duration_s=0.05, variation=(("friction", f),)) for f in (1.0, 1000.0)]
    with pytest.raises(TwinError, match=r"variant 41 \(friction=1000\)"):
        run_chunk((40, configs))
