"""The Python API (``import twin``, twin/api.py): lazy, no clash with the command modules, the metrics
and signals of a run, batches giving what single runs give, the example notebook."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO, params_variant

import twin
from twin import api
from twin.errors import ParameterError, TwinError
from twin.record.timeseries import derived_columns


def test_import_twin_loads_no_simulator_and_the_commands_keep_their_names():
    code = ("import sys, twin; assert not {'numba', 'twin.sim.simulation', 'twin.api'} & set(sys.modules); "
            "import twin.run, twin.sweep, twin.reproduce; "
            "assert callable(twin.simulate) and twin.run.__name__ == 'twin.run'; "
            "from twin import sweep; assert sweep.__name__ == 'twin.sweep'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_package_offers_the_api_and_nothing_else_by_accident():
    assert twin.simulate is api.simulate and twin.RunConfig is api.RunConfig and twin.TwinError is TwinError
    assert set(twin.__all__) <= set(dir(twin))
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        twin.simulat  # noqa: B018


def test_every_public_name_has_an_example():
    for name in ("config", "variants", "simulate", "simulate_many", "Result"):
        assert "Example::" in getattr(api, name).__doc__, name


def test_a_config_takes_plain_values():
    cfg = twin.config(controller="asmc", model=str(REPO / "models" / "feed_drive_xy.xml"), disturbance_N=10,
                      variation={"carriage_mass": 1.1})
    assert cfg.model == REPO / "models" / "feed_drive_xy.xml" and isinstance(cfg.model, Path)
    assert cfg.disturbance_N == (10.0, 10.0) and cfg.variation == (("carriage_mass", 1.1),)
    assert twin.config(cfg, seed=3) == twin.RunConfig(controller="asmc", model=cfg.model, disturbance_N=(10.0, 10.0),
                                                      variation=(("carriage_mass", 1.1),), seed=3)
    with pytest.raises(ParameterError, match="no field 'durations'"):
        twin.config(durations=1.0)


def test_variants_are_the_grid_last_name_fastest():
    base = twin.config(variation={"friction": 2.0})
    configs = twin.variants(base, {"gain.k": [0.5, 1.0]}, carriage_mass=np.array([0.9, 1.1]))
    assert [c.variation for c in configs] == [
        (("friction", 2.0), ("gain.k", k), ("carriage_mass", m)) for k in (0.5, 1.0) for m in (0.9, 1.1)]


def test_a_run_gives_its_metrics_and_the_signals_they_come_from():
    result = twin.simulate(controller="asmcu", duration_s=0.2)
    assert result.ok and result.status == "ok" and not result.message
    periods = result.report.periods
    assert periods == 1000
    for axis in ("x1", "x2"):
        assert np.abs(result[f"{axis}/error_m"]).max() == result.metric("max_abs_error_m", axis)
        assert result.metrics[axis]["max_abs_error_m"] == result.metric("max_abs_error_m", axis)
    assert result.columns[0] == "sim_time_s" and result.columns[-4:] == derived_columns(("x1", "x2"))
    assert "x1/ctrl/k_hat_1_s" in result.columns
    assert all(len(result[c]) == periods for c in result.columns)
    np.testing.assert_allclose(np.diff(result["sim_time_s"]), 2e-4, rtol=1e-9)
    assert result.to_json()["status"] == "ok"
    with pytest.raises(KeyError, match="not a signal"):
        result["x1/error_um"]


def test_a_bad_configuration_raises_the_twins_error():
    with pytest.raises(TwinError, match="unknown scenario 'nope'"):
        twin.simulate(scenario="nope")


def test_a_diverged_run_comes_back_with_what_it_simulated(tmp_path):
    params = params_variant(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 1e6")
    result = twin.simulate(controller="cascade", params=str(params))
    assert result.status == "diverged" and "diverged" in result.message
    assert 0 < len(result["x1/error_m"]) == result.report.periods
    assert np.abs(result["x1/error_m"]).max() == result.metric("max_abs_error_m", "x1")


def test_many_runs_give_what_each_gives_alone():
    base = twin.config(controller="asmcu", duration_s=0.1)
    configs = [*twin.variants(base, carriage_mass=[0.8, 1.2]), twin.config(base, controller="asmc")]
    seen = []
    results = twin.simulate_many(configs, series=True, progress=seen.append)
    assert [r.config for r in results] == configs and seen[-1] == 3
    for cfg, many in zip(configs, results):
        alone = twin.simulate(cfg)
        assert many.to_json() == alone.to_json()
        for name in alone.columns:
            np.testing.assert_array_equal(many[name], alone[name], err_msg=name)
    assert twin.simulate_many(configs[:1])[0].series is None
    with pytest.raises(ValueError, match="series=True"):
        twin.simulate_many(configs[:1])[0]["x1/error_m"]


def test_the_signals_as_arrow_and_pandas():
    pytest.importorskip("pyarrow")
    pandas = pytest.importorskip("pandas")
    result = twin.simulate(controller="asmc", duration_s=0.05)
    table = result.to_arrow()
    assert table.column_names == list(result.columns) and table.num_rows == 250
    assert b"twin.run" in table.schema.metadata
    frame = result.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == list(result.columns)
    assert frame["x1/error_m"].abs().max() == result.metric("max_abs_error_m", "x1")


def test_without_pandas_the_error_names_the_extra(monkeypatch):
    result = twin.simulate(controller="asmc", duration_s=0.01)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"feed-drive-twin\[data\]"):
        result.to_pandas()


@pytest.mark.slow
def test_the_example_notebook_runs():
    proc = subprocess.run([sys.executable, str(REPO / "examples" / "notebook.py")], capture_output=True, text=True,
                          cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "below ASMC's" in proc.stdout and proc.stdout.count("\n") > 10


def test_the_docstring_examples_run():
    """Every ``Example::`` of the API, in the order a reader meets them, runs as written (each may use
    the names the ones before it made)."""
    namespace = {"twin": twin}
    for name in ("config", "variants", "simulate", "simulate_many", "Result"):
        block = getattr(api, name).__doc__.split("Example::", 1)[1]
        code = []
        for line in block.splitlines()[1:]:
            if line.strip() and not line.startswith(" " * 8):
                break
            code.append(line)
        source = textwrap.dedent("\n".join(code))
        exec(compile(source, f"twin.api.{name} example", "exec"), namespace)


def test_a_plant_mujoco_warns_about_raises_the_twins_error_and_prints_nothing(capfd):
    with pytest.raises(TwinError, match="MuJoCo warns about this model: Inertia matrix"):
        twin.simulate(twin.config(variation={"inertia": 1e-12}, duration_s=0.05))
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize(("fields", "says"), [({"seed": -1}, "seed must be a non-negative integer"),
                                              ({"seed": 1.5}, "seed must be a non-negative integer"),
                                              ({"duration_s": "0.1"}, "duration_s must be finite numbers"),
                                              ({"disturbance_N": (math.nan, 1.0)}, "disturbance_N must be finite"),
                                              ({"delay_steps": 3}, "delay_steps must be 0 or 1")])
def test_a_field_of_the_wrong_kind_raises_the_twins_error(fields, says):
    with pytest.raises(TwinError, match=says):
        twin.simulate(twin.config(**fields))
