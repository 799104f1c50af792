"""The time-series file (``twin.run --timeseries``, twin/record/timeseries.py): the columns Rerun shows,
the values the metrics come from, complete or absent, also for a run that did not finish."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO, params_variant, run_cli

from twin import run as run_command
from twin.record import timeseries
from twin.record.derived import DerivedSignals
from twin.record.rerun_sink import RerunSink
from twin.record.timeseries import TIME_COLUMN, TimeseriesSink, derived_columns
from twin.sim.rows import Sink
from twin.sim.simulation import RunConfig, prepare, run

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pacsv = pytest.importorskip("pyarrow.csv")


def _read(path: Path):
    return pq.read_table(path) if path.suffix == ".parquet" else pacsv.read_csv(path)


def _electrical(setup):
    return {p.name: p for p in setup.plant.params}


def _no_staging_left(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".part")]


def _assert_metrics_from_file(path: Path, metrics: dict) -> None:
    """The file's errors give the metrics JSON's maxima exactly, and it has a row per simulated period."""
    table = _read(path)
    assert table.num_rows == round(metrics["simulated_s"] / 2e-4)
    for axis, m in metrics["axes"].items():
        assert np.abs(table.column(f"{axis}/error_m").to_numpy()).max() == m["max_abs_error_m"]
        assert np.abs(table.column(f"{axis}/table_error_m").to_numpy()).max() == m["table_max_abs_error_m"]


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_the_file_holds_every_period_with_the_values_of_the_metrics(tmp_path, suffix):
    setup = prepare(RunConfig(controller="asmcu", duration_s=0.3))
    path = tmp_path / f"run{suffix}"
    sink = TimeseriesSink(path, _electrical(setup))
    report = run(setup, [sink], block_steps=400, keep_series=True)
    assert report.ok and not sink.errors
    _assert_metrics_from_file(path, report.to_json())
    table = _read(path)
    rows = report.series
    assert table.column_names == [TIME_COLUMN, *list(rows)[1:], *derived_columns(("x1", "x2"))]
    np.testing.assert_array_equal(table.column(TIME_COLUMN).to_numpy(), rows["time_s"])
    for name in list(rows)[1:]:
        np.testing.assert_array_equal(table.column(name).to_numpy(), rows[name], err_msg=name)
    energy = table.column("energy/x1_J").to_numpy()[-1] + table.column("energy/x2_J").to_numpy()[-1]
    assert energy == pytest.approx(report.energy_J("electrical"), rel=1e-12)
    np.testing.assert_allclose(table.column("energy/total_J").to_numpy()[-1], energy, rtol=1e-12)
    _no_staging_left(tmp_path)


def test_a_parquet_file_carries_the_run_and_its_status(tmp_path):
    setup = prepare(RunConfig(controller="asmc", duration_s=0.05))
    path = tmp_path / "run.parquet"
    run(setup, [TimeseriesSink(path, _electrical(setup))])
    meta = pq.read_metadata(path).metadata
    assert meta[b"twin.status"] == b"ok"
    assert json.loads(meta[b"twin.run"])["controller"] == "asmc"


class _FakeRerun:
    """Stands in for a Rerun recording stream: keeps the entity paths sent at the control rate."""

    def __init__(self):
        self.scalars: set[str] = set()

    def log(self, path, *args, **kwargs) -> None:
        pass

    def send_columns(self, path, indexes, columns) -> None:
        self.scalars.add(path)

    def flush(self, timeout_sec=None) -> None:
        pass


class _ControlRate(RerunSink):
    """The Rerun sink without the 125 Hz poses of the 3D twin and the tool."""

    def write_snapshots(self, times_s, qpos) -> None:
        pass


def test_the_columns_are_the_rerun_entity_paths_of_the_scalars(tmp_path):
    """Every column but the time is a path Rerun plots, and every control-rate scalar Rerun plots is a
    column (only its um copies of the errors are not repeated)."""
    setup = prepare(RunConfig(controller="asmcu", duration_s=0.02))
    path = tmp_path / "run.parquet"
    rec = _FakeRerun()
    rerun = _ControlRate(rec, setup.plant.model, setup.trajectory, DerivedSignals(_electrical(setup), 2e-4))
    run(setup, [rerun, TimeseriesSink(path, _electrical(setup))])
    columns = set(_read(path).column_names) - {TIME_COLUMN}
    assert columns <= rec.scalars
    assert rec.scalars - columns == {f"{axis}/{name}_um" for axis in ("x1", "x2") for name in ("error", "table_error")}
    assert {"x1/error_m", "x1/force_cmd_N", "x1/current_A", "x1/ctrl/k_hat_1_s", "xy/contour_error_um"} <= columns


def test_small_live_blocks_are_gathered_into_groups(tmp_path):
    setup = prepare(RunConfig(controller="asmcu", duration_s=2.0))
    path = tmp_path / "run.parquet"
    run(setup, [TimeseriesSink(path, _electrical(setup))], block_steps=250)
    assert pq.ParquetFile(path).metadata.num_row_groups == 2


class _Interrupt(Sink):
    """Raises KeyboardInterrupt (as a Ctrl-C the loop's handler did not see) in block ``at``."""

    def __init__(self, at: int):
        self.at = at

    def write(self, block) -> None:
        self.at -= 1
        if self.at == 0:
            raise KeyboardInterrupt


def test_an_interrupted_run_writes_the_part_that_ran(tmp_path):
    setup = prepare(RunConfig(controller="asmcu", duration_s=1.0))
    path = tmp_path / "run.csv"
    report = run(setup, [TimeseriesSink(path, _electrical(setup)), _Interrupt(at=3)], block_steps=500)
    assert report.status == "interrupted" and report.periods == 1500
    _assert_metrics_from_file(path, report.to_json())
    _no_staging_left(tmp_path)


def test_a_file_that_fails_during_the_run_is_removed_and_the_run_goes_on(tmp_path, monkeypatch):
    setup = prepare(RunConfig(controller="asmcu", duration_s=0.3))
    path = tmp_path / "run.parquet"
    path.write_text("a good file of an earlier run")
    sink = TimeseriesSink(path, _electrical(setup))
    real = timeseries.series_table
    calls = []

    def full_disk(*args, **kwargs):
        calls.append(1)
        if len(calls) > 2:          # the schema, the first group: then the disk is full
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(timeseries, "series_table", full_disk)
    monkeypatch.setattr(timeseries, "GROUP_ROWS", 500)
    report = run(setup, [sink], block_steps=500)
    assert report.ok
    assert len(sink.errors) == 1 and "No space left on device" in sink.errors[0] and str(path) in sink.errors[0]
    assert path.read_text() == "a good file of an earlier run"
    _no_staging_left(tmp_path)


def _main(capsys, *args: str) -> tuple[int, str]:
    code = run_command.main(["--duration", "0.01", *args])
    return code, capsys.readouterr().err


def test_an_unknown_suffix_is_a_one_line_usage_error(tmp_path, capsys):
    code, err = _main(capsys, "--timeseries", str(tmp_path / "run.xlsx"), "--metrics-json", str(tmp_path / "m.json"))
    assert code == 2 and err.count("\n") == 1 and "'.xlsx'" in err and ".parquet or .csv" in err
    assert not list(tmp_path.iterdir())


def test_without_pyarrow_the_error_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    code, err = _main(capsys, "--timeseries", str(tmp_path / "run.parquet"))
    assert code == 2 and err.count("\n") == 1 and "feed-drive-twin[data]" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("clash", ["--model", "--metrics-json"])
def test_the_file_is_checked_against_the_other_files(tmp_path, capsys, clash):
    path = tmp_path / "model.csv"
    path.write_bytes((REPO / "models" / "feed_drive_xy.xml").read_bytes())
    code, err = _main(capsys, "--timeseries", str(path), clash, str(path))
    assert code == 2 and err.count("\n") == 1 and "--timeseries" in err
    assert path.read_bytes() == (REPO / "models" / "feed_drive_xy.xml").read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_the_command_writes_the_metrics_values(tmp_path, suffix):
    path, metrics = tmp_path / f"run{suffix}", tmp_path / "m.json"
    proc = run_cli("--duration", "0.3", "--timeseries", str(path), "--metrics-json", str(metrics))
    assert proc.returncode == 0, proc.stderr
    _assert_metrics_from_file(path, json.loads(metrics.read_text()))
    _no_staging_left(tmp_path)


@pytest.mark.slow
def test_a_diverged_run_writes_its_time_series(tmp_path):
    params = params_variant(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 1e6")
    path, metrics = tmp_path / "run.parquet", tmp_path / "m.json"
    proc = run_cli("--controller", "cascade", "--params", str(params), "--timeseries", str(path),
                   "--metrics-json", str(metrics))
    assert proc.returncode == 1 and "diverged" in proc.stderr
    result = json.loads(metrics.read_text())
    assert result["status"] == "diverged"
    _assert_metrics_from_file(path, result)
    assert pq.read_metadata(path).metadata[b"twin.status"] == b"diverged"


@pytest.mark.slow
def test_ctrl_c_leaves_the_time_series_of_the_part_that_ran(tmp_path):
    path, metrics = tmp_path / "run.parquet", tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "120", "--timeseries", str(path),
                             "--metrics-json", str(metrics)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    result = json.loads(metrics.read_text())
    assert result["status"] == "interrupted" and result["simulated_s"] > 0.2
    _assert_metrics_from_file(path, result)
    _no_staging_left(tmp_path)
