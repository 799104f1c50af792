"""``--dask``: the same sweep on a Dask cluster (twin.sim.cluster) gives the local sweep's CSV, bit for bit,
through a dead worker; a lost scheduler ends it with exit 1 and the rows so far. Loopback only."""

from __future__ import annotations

import contextlib
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import REPO, cli

from control import DEFAULT_PARAMS_FILE
from twin import sweep
from twin.plant.feed_drive import DEFAULT_MODEL
from twin.sim.cluster import _rebased
from twin.sim.simulation import RunConfig

# the realistic profile: encoder and current noise drawn from each variant's seed
SWEEP = ("--vary", "inertia=0.9:1.1:3", "--vary", "friction=0.5,1.5", "--controller", "asmc", "asmcu",
         "--scenario", "paper-experiment", "--duration", "0.05")
LONG_SWEEP = ("--vary", "inertia=0.8:1.2:16", "--duration", "0.4", "--batch-size", "1")
"""Long enough (about 16 x 0.2 s on each of two workers) to lose a worker or the scheduler under it."""


def _local_csv(tmp_path: Path, args: tuple[str, ...], name: str) -> str:
    out = tmp_path / name
    assert sweep.main([*args, "--out", str(out)]) == 0
    return out.read_text()


@pytest.fixture(scope="module")
def local_csv(tmp_path_factory) -> str:
    return _local_csv(tmp_path_factory.mktemp("local"), SWEEP, "local.csv")


@contextlib.contextmanager
def scheduler_and_workers(folder: Path, workers: int = 2):
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (single-threaded workers without a
    nanny, so that killing one kills the worker); yields (address, scheduler, workers)."""
    file = folder / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(file)], **quiet)]
    try:
        deadline = time.monotonic() + 60
        while not file.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None, "the scheduler did not start"
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        procs += [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(file),
                                    "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard"], **quiet)
                  for _ in range(workers)]
        from distributed import Client
        with Client(address, timeout="20s") as client:
            client.wait_for_workers(workers, timeout=60)
        yield address, procs[0], procs[1:]
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def _sweep_until(args: list[str], runs_done: int, then) -> subprocess.CompletedProcess:
    """Run a sweep; once its progress shows ``runs_done`` runs finished, call ``then()``; return how it ended."""
    proc = subprocess.Popen([sys.executable, "-m", "twin.sweep", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("sweep: ") and int(line.split()[1].split("/")[0]) >= runs_done:
            then()
            break
    out, rest = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "".join(lines) + rest)


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(path.open()))


@pytest.mark.slow
def test_a_sweep_on_a_local_cluster_writes_the_local_sweeps_csv_bit_for_bit(tmp_path, local_csv):
    out = tmp_path / "cluster.csv"
    proc = cli("twin.sweep", *SWEEP, "--dask", "local:2", "--out", str(out), timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == local_csv
    progress = [line for line in proc.stderr.splitlines() if line.startswith("sweep: ")]
    assert progress[0].startswith("sweep: 0/12 runs") and progress[-1].startswith("sweep: 12/12 runs")
    assert any("s left)" in line for line in progress)


@pytest.mark.slow
def test_a_plugin_sweeps_on_a_local_cluster_as_it_does_here(tmp_path):
    """A plug-in controller (a file at the same path on every worker) gives the local sweep's CSV."""
    args = ("--controller", f"{REPO / 'examples' / 'pd_feedforward.py'}:PDFeedforward", "--vary", "inertia=0.9,1.1",
            "--duration", "0.05")
    here, there = tmp_path / "here.csv", tmp_path / "there.csv"
    assert cli("twin.sweep", *args, "--out", str(here)).returncode == 0
    proc = cli("twin.sweep", *args, "--dask", "local:2", "--out", str(there), timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert there.read_text() == here.read_text()


@pytest.mark.slow
def test_a_sweep_on_a_scheduler_and_two_workers_writes_the_local_sweeps_csv(tmp_path, local_csv):
    with scheduler_and_workers(tmp_path) as (address, _, _):
        out = tmp_path / "remote.csv"
        proc = cli("twin.sweep", *SWEEP, "--dask", address, "--out", str(out), timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == local_csv


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_has_its_chunk_rerun_and_every_row_is_there_once(tmp_path):
    expected = _local_csv(tmp_path, LONG_SWEEP, "local.csv")
    with scheduler_and_workers(tmp_path) as (address, _, workers):
        out = tmp_path / "remote.csv"
        proc = _sweep_until([*LONG_SWEEP, "--dask", address, "--out", str(out)], 2, workers[0].kill)
    assert proc.returncode == 0, proc.stderr
    assert workers[0].returncode is not None
    assert out.read_text() == expected          # every variant once, in order, bit for bit


@pytest.mark.slow
def test_a_scheduler_stopped_mid_sweep_is_exit_1_one_line_and_the_rows_so_far(tmp_path):
    with scheduler_and_workers(tmp_path) as (address, scheduler, _):
        out = tmp_path / "remote.csv"
        started = time.monotonic()
        proc = _sweep_until([*LONG_SWEEP, "--dask", address, "--out", str(out)], 2, scheduler.kill)
    assert proc.returncode == 1, proc.stderr
    assert time.monotonic() - started < 60
    errors = [line for line in proc.stderr.splitlines() if not line.startswith("sweep: ")]
    assert len(errors) == 1 and "lost the Dask scheduler" in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr
    rows = _rows(out)
    assert 2 <= len(rows) < 16 and len({r["variant"] for r in rows}) == len(rows)
    assert all(r["status"] == "ok" for r in rows)
    assert f"the {len(rows)} of 16 runs finished are written" in errors[0]


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line_and_exit_2_within_the_connect_timeout(tmp_path):
    import socket
    with socket.socket() as s:          # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    started = time.monotonic()
    proc = cli("twin.sweep", "--vary", "inertia=1", "--duration", "0.05", "--dask", f"tcp://127.0.0.1:{port}",
               "--out", str(tmp_path / "s.csv"), timeout=60)
    assert proc.returncode == 2 and time.monotonic() - started < 30
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no Dask scheduler answered" in lines[0], proc.stderr
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize(("value", "needle"), [
    ("bogus", "neither local:N nor a scheduler address"),
    ("local:0", "1 to 256 workers"),
    ("local:x", "neither local:N"),
    ("http://host:8786", "neither local:N"),
])
def test_a_bad_dask_address_is_one_line_and_exit_2(tmp_path, capsys, value, needle):
    with pytest.raises(SystemExit) as stop:
        sweep.main(["--vary", "inertia=1", "--dask", value, "--out", str(tmp_path / "s.csv")])
    assert stop.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]


def test_without_distributed_dask_names_the_extra(tmp_path, capsys, monkeypatch):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(SystemExit) as stop:
        sweep.main(["--vary", "inertia=1", "--dask", "local:2", "--out", str(tmp_path / "s.csv")])
    assert stop.value.code == 2
    assert "pip install 'feed-drive-twin[cluster]'" in capsys.readouterr().err


def test_a_task_reads_the_shipped_files_of_the_worker_that_runs_it(tmp_path):
    """The client's install may sit elsewhere than a worker's: shipped paths move, a user's own stay."""
    client = {"models": "/client/models", "control": "/client/control"}
    here = {"models": str(DEFAULT_MODEL.parent), "control": str(DEFAULT_PARAMS_FILE.parent)}
    own = tmp_path / "mine.toml"
    configs = [RunConfig(model=Path("/client/models") / DEFAULT_MODEL.name, params=own),
               RunConfig(params=Path("/client/control/calibrated/x.toml"))]
    first, second = _rebased([(0, configs)], client, here)[0][1]
    assert first.model == DEFAULT_MODEL and first.params == own
    assert second.params == DEFAULT_PARAMS_FILE.parent / "calibrated" / "x.toml"
    assert second.model == DEFAULT_MODEL


CALIBRATION = """controller = "asmc"
scenario = "paper-experiment"
seeds = 2
duration_s = 0.05
[targets.x1]
max_abs_error_m = 2e-6
[targets.x2]
max_abs_error_m = 2e-6
[fit]
eps = [1.0e-4, 1.0e-2]
"""


@pytest.mark.slow
def test_a_calibration_on_a_local_cluster_evaluates_what_it_evaluates_here(tmp_path):
    targets = tmp_path / "targets.toml"
    targets.write_text(CALIBRATION)
    reports = []
    for name, extra in (("here", []), ("cluster", ["--dask", "local:2"])):
        out = tmp_path / f"{name}.toml"
        proc = cli("twin.calibrate", str(targets), "--out", str(out), "--grid", "3", "--max-evaluations", "2",
                   "--quiet", *extra, timeout=180)
        assert proc.returncode == 0, proc.stderr
        reports.append(json.loads(out.with_suffix(".json").read_text()))
    here, cluster = reports
    assert cluster["evaluations"] == here["evaluations"] and cluster["J"] == here["J"]


@pytest.mark.slow
def test_the_reproductions_runs_on_a_local_cluster_are_the_runs_here():
    import numpy as np

    from twin.paper.jobs import build_jobs, run_jobs
    jobs = [job for job in build_jobs(0.05, 1) if job.key[0] in ("table4", "fig16")][:4]
    here = run_jobs(jobs, 1, progress=False)
    cluster = run_jobs(jobs, 1, progress=False, dask="local:2")
    assert list(cluster) == list(here)
    for key, (report, series) in here.items():
        assert cluster[key][0] == report
        assert all(np.array_equal(cluster[key][1][name], values) for name, values in series.items())
