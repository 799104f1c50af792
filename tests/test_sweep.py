"""``python -m twin.sweep``: the CSV and plot of a grid or Monte-Carlo sweep, and its bad-input discipline."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys

import pytest
from helpers import REPO, cli
from PIL import Image

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses


def _sweep(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return cli("twin.sweep", *args, timeout=timeout)


def test_a_grid_sweep_writes_one_row_per_controller_and_variant_and_a_heat_map(tmp_path):
    out = tmp_path / "grid.csv"
    proc = _sweep("--vary", "inertia=0.8:1.2:3", "--vary", "friction=0.5,1.5", "--controller", "asmc", "asmcu",
                  "--duration", "0.2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 * 3 * 2
    assert {r["controller"] for r in rows} == {"asmc", "asmcu"}
    assert {(float(r["inertia"]), float(r["friction"])) for r in rows} == {
        (m, f) for m in (0.8, 1.0, 1.2) for f in (0.5, 1.5)}
    assert all(r["status"] == "ok" and float(r["x1_max_abs_error_m"]) > 0.0 for r in rows)
    # friction changes the energy; the plot exists and is an image
    energies = {float(r["energy_electrical_J"]) for r in rows if r["controller"] == "asmcu"}
    assert len(energies) == 6
    with Image.open(out.with_suffix(".png")) as image:
        assert image.size[0] > 400
    assert "asmcu" in proc.stdout and "wrote" in proc.stdout


def test_a_monte_carlo_sweep_is_reproducible_from_its_seed(tmp_path):
    args = ("--vary", "inertia=0.7:1.3", "--vary", "gain.k=0.5:2", "--samples", "4", "--duration", "0.1")
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    assert _sweep(*args, "--out", str(first)).returncode == 0
    assert _sweep(*args, "--out", str(second)).returncode == 0
    assert first.read_text() == second.read_text()
    masses = [float(r["inertia"]) for r in csv.DictReader(first.open())]
    assert len(set(masses)) == 4 and all(0.7 <= m <= 1.3 for m in masses)


@pytest.mark.parametrize(("args", "needle"), [
    (["--vary", "inertia"], "NAME=LO:HI:N"),
    (["--vary", "bogus=1,2"], "unknown variation 'bogus'"),
    (["--vary", "inertia=0:1:3"], "inertia must be a positive"),
    (["--vary", "inertia=1:nan:3"], "finite numbers"),
    (["--vary", "inertia=0.5:1.5"], "needs --samples"),
    (["--vary", "inertia=0.5:1.5", "--samples", "0"], "--samples must be"),
    (["--vary", "inertia=1,2", "--vary", "inertia=3"], "given twice"),
    (["--vary", "gain.k=2", "--controller", "cascade"], "the controller cascade has none"),
    (["--vary", "gain.nope=2"], "unknown variation 'gain.nope'"),
    (["--vary", "inertia=1", "--threads", "-1"], "--threads"),
    (["--vary", "inertia=1", "--batch-size", "0"], "--batch-size"),
    (["--vary", "inertia=1", "--model", "/nonexistent.xml"], "nonexistent"),
    (["--vary", "friction=1,1000"], "variant 1 (friction=1000): nominal: axis x1 needs"),   # refused before running
    (["--vary", "gain.alpha=2", "--controller", "asmc"], "asmc does not use gain.alpha"),
    (["--vary", "inertia=1", "--plot", "OUT"], "--out and --plot name the same file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    args = [str(tmp_path / "s.csv") if a == "OUT" else a for a in args]
    proc = _sweep(*args, "--duration", "0.1", "--out", str(tmp_path / "s.csv"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "s.csv").exists()


def test_the_progress_says_when_the_variants_are_checked_and_how_long_is_left(tmp_path):
    proc = _sweep("--vary", "inertia=0.9:1.1:4", "--duration", "0.05", "--batch-size", "2",
                  "--out", str(tmp_path / "s.csv"))
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("sweep: ")]
    assert lines[0].startswith("sweep: 0/4 runs (") and lines[-1].startswith("sweep: 4/4 runs (")
    assert "s left)" in lines[1] and "left" not in lines[-1]


def _progress_lines(proc: subprocess.Popen, count: int) -> list[str]:
    """The first ``count`` progress lines of a running sweep (its other lines dropped)."""
    lines = []
    for line in proc.stderr:
        if line.startswith("sweep: "):
            lines.append(line)
            if len(lines) == count:
                break
    return lines


def _popen_sweep(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "twin.sweep", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_a_sweep_of_100000_samples_shows_its_progress_within_a_second_and_keeps_its_rows_on_sigint(tmp_path):
    """The variants are checked in their chunks (a few up front): the first progress line comes at once,
    the second says how long is left, and Ctrl-C leaves a CSV of the variants finished, exit 130."""
    out = tmp_path / "big.csv"
    proc = _popen_sweep("--vary", "inertia=0.8:1.2", "--vary", "friction=0.5:1.5", "--samples", "100000",
                        "--duration", "0.05", "--batch-size", "32", "--out", str(out))
    try:
        first, second = _progress_lines(proc, 2)
        assert first.startswith("sweep: 0/100000 runs (")
        assert float(first.split("(")[1].split(" s")[0]) < 1.0      # seconds since the sweep started
        assert second.startswith("sweep: 32/100000 runs (") and "s left)" in second
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    errors = [line for line in stderr.splitlines() if not line.startswith("sweep: ")]
    assert len(errors) == 1 and "interrupted by SIGINT" in errors[0], stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) >= 32 and len(rows) % 32 == 0       # whole chunks: the one cut short is not a row
    assert [int(r["variant"]) for r in rows] == list(range(len(rows)))
    assert all(r["status"] == "ok" for r in rows)
    assert f"the {len(rows)} of 100000 runs finished are written" in errors[0]


@pytest.mark.slow
def test_a_variant_mujoco_warns_about_is_refused_by_name_and_nothing_is_printed_raw(tmp_path):
    proc = cli("twin.sweep", "--vary", "inertia=1e-12,1", "--duration", "0.05", "--out", str(tmp_path / "s.csv"),
               cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "variant 0 (inertia=1e-12)" in lines[0] and "MuJoCo warns about this model: Inertia matrix" in lines[0]
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists() and not (tmp_path / "s.csv").exists()
