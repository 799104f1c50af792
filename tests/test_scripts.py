"""The report scripts run end to end (short runs), so the docs they write cannot rot."""

from __future__ import annotations

import pytest
from helpers import cli, script

from twin.plant.feed_drive import AXES

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses


def test_paper_sim_script(tmp_path):
    out = tmp_path / "paper-sim.md"
    script("paper_sim.py", "--duration", "0.3", "--out", str(out))
    text = out.read_text()
    for needle in ("| asmcu |", "| asmc |", "| cascade |", "ASMCU/ASMC paper", "| literal | 1 |", "(2.50)"):
        assert needle in text
    # its Table 4 row is the twin's run of the same conditions, to the printed digit
    from twin.sim.simulation import RunConfig, prepare, run
    asmcu = run(prepare(RunConfig(controller="asmcu", duration_s=0.3)))
    cells = [f"{getattr(asmcu.axes[a], m) * 1e6:.3f}" for m in ("max_abs_error_m", "mean_abs_error_m") for a in AXES]
    row = next(line for line in text.splitlines() if line.startswith("| asmcu | "))
    assert [c.split()[0] for c in row.split("|")[2:6]] == cells


def test_model_report_script(tmp_path):
    out = tmp_path / "model-report.md"
    script("model_report.py", "--out", str(out))
    text = out.read_text()
    assert "## Table 1 by identification" in text and "| x2 | Je [N s^2/m] |" in text
    # each identified value is the model's own Table 1 value within 0.5 %, and its printed difference is right
    from helpers import PARAMS
    for axis in AXES:
        row = next(line for line in text.splitlines() if line.startswith(f"| {axis} | Je [N s^2/m] |"))
        identified, table1, difference = (c.strip() for c in row.split("|")[3:6])
        assert float(table1) == PARAMS.plant[axis].Je
        assert float(identified) == pytest.approx(PARAMS.plant[axis].Je, rel=5e-3)
        assert float(difference.rstrip(" %")) == pytest.approx((float(identified) / float(table1) - 1) * 100, abs=2e-3)


def test_paper_experiment_script(tmp_path):
    out = tmp_path / "paper-experiment.md"
    script("paper_experiment.py", "--seeds", "2", "--duration", "0.3", "--out", str(out))
    text = out.read_text()
    for needle in ("| asmcig |", "(44.3)", "energy, ASMCU / ASMCIG", "One sample of computation delay"):
        assert needle in text


def _reproduce(*args):
    return cli("twin.reproduce", *args)


def test_reproduce_command_reduced(tmp_path):
    """python -m twin.reproduce on short runs writes results.md with every section and every figure."""
    proc = _reproduce("--duration", "0.3", "--seeds", "2", "--out", str(tmp_path), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "results.md").read_text()
    for needle in ("## The paper's claims", "33.33 %", "about 64 %", "reduced by 2 %", "## Table 4", "(2.50)",
                   "## Table 5", "(44.3)", "## Fig. 16", "feed_drive_xy_je-10_be+10.xml", "## Fig. 17", "-67.9 %",
                   "-35.5 %", "### paper-experiment", "circular deviation", "Wall time"):
        assert needle in text, needle
    figures = {p.name for p in (tmp_path / "figures").glob("*.png")}
    for n in ("03", "04", "06", "07", "08", "09", "10", "11", "12", "13", "14", "15", "16", "17"):
        assert any(f.startswith(f"fig{n}-") for f in figures), n
    assert {"contour-circle-paper-sim.png", "contour-circle-paper-experiment.png"} <= figures
    for name in figures:     # every image the report links exists
        assert f"figures/{name}" in text


def test_reproduce_bad_input_is_one_line(tmp_path):
    """An unknown option or a bad value: one line on stderr, exit status 2, nothing written."""
    for args in (["--bogus"], ["--seeds", "0"], ["--duration", "-1"], ["--processes", "x"]):
        proc = _reproduce(*args, "--out", str(tmp_path / "out"))
        assert proc.returncode == 2, args
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_bench_script(tmp_path):
    out = tmp_path / "performance.md"
    script("bench.py", "--duration", "0.05", "--repeat", "1", "--variants", "4", "--singles", "1",
            "--batch-duration", "0.05", "--process-duration", "0.05", "--sweep-variants", "2", "--sweep-duration",
            "0.05", "--soak", "0.2", "--out", str(out))
    text = out.read_text()
    for needle in ("| asmcu |", "| cascade |", "Targets (issue 13)", "run_batch, 4 variants", "Memory of a 0.2 s run",
                   '"peak_rss_MB"', "python -m twin.sweep --vary inertia=0.8:1.2:2", "ratio before"):
        assert needle in text
    # the numbers the text states are the ones measured (the JSON at its end)
    import json
    result = json.loads(text.split("```json", 1)[1].split("```", 1)[0])
    single = result["single"]
    for c, ratio in single["ratio"].items():
        assert ratio == pytest.approx(single["closed_loop_s"][c] / single["bare_s"][c], rel=1e-12)
        assert f"| {c} | {single['bare_s'][c] / single['periods'] * 1e6:.2f} |" in text
    assert 0.0 < max(single["period_without_physics_us"].values()) < 50.0
    worst = max(single["ratio"], key=single["ratio"].get)
    assert f"at most {single['ratio'][worst]:.3f} ({worst})" in text


def test_a_diverged_reproduction_run_exits_1_not_2(tmp_path, monkeypatch, capsys):
    """A run of the reproduction that diverges is a failed run (exit 1, one line), as the README's table says."""
    from twin import reproduce
    from twin.errors import SimulationError
    from twin.paper import jobs

    def diverge(job):
        raise SimulationError(f"{' '.join(map(str, job.key))}: simulation diverged at t = 0.1000 s")
    monkeypatch.setattr(jobs, "run_job", diverge)
    assert reproduce.main(["--duration", "0.01", "--seeds", "1", "--processes", "1", "--no-progress",
                           "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "diverged" in err and not (tmp_path / "out" / "results.md").exists()


def test_every_template_field_of_the_report_is_filled(tmp_path):
    """The report's templates name only fields the analysis fills (the reduced run renders results.md and
    its parts; the part for missing calibration files is rendered here)."""
    import re

    from twin.paper.report import TEMPLATES, render
    assert render("calibrated_missing", {}).startswith("## Calibrated on ASMC")
    names = {m for f in TEMPLATES.glob("*.md") for m in re.findall(r"\$\{(\w+)\}", f.read_text())}
    assert names and all(re.fullmatch(r"[a-z][a-z0-9_]*", n) for n in names)


def test_a_reproduction_that_fails_at_the_end_leaves_nothing_half_written(tmp_path, monkeypatch, capsys):
    """The report is written beside its place and moved there at the end: a failure while writing it
    leaves the output folder without a new results.md or figure, and no staging folder."""
    from twin import reproduce

    def full_disk(*args):
        raise OSError(28, "No space left on device", "results.md")
    monkeypatch.setattr(reproduce, "results_text", full_disk)
    out = tmp_path / "out"
    assert reproduce.main(["--duration", "0.01", "--seeds", "1", "--processes", "1", "--no-progress",
                           "--out", str(out)]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert not out.exists()             # it made the folder: nothing written leaves no empty folder either
