"""The report scripts run end to end (short runs), so the docs they write cannot rot."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def _script(name, *args):
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / name), *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_paper_sim_script(tmp_path):
    out = tmp_path / "paper-sim.md"
    _script("paper_sim.py", "--duration", "0.3", "--out", str(out))
    text = out.read_text()
    for needle in ("| asmcu |", "| asmc |", "| cascade |", "ASMCU/ASMC paper", "| literal | 1 |", "(2.50)"):
        assert needle in text


def test_model_report_script(tmp_path):
    out = tmp_path / "model-report.md"
    _script("model_report.py", "--out", str(out))
    text = out.read_text()
    assert "## Table 1 by identification" in text and "| x2 | Je [N s^2/m] |" in text


def test_paper_experiment_script(tmp_path):
    out = tmp_path / "paper-experiment.md"
    _script("paper_experiment.py", "--seeds", "2", "--duration", "0.3", "--out", str(out))
    text = out.read_text()
    for needle in ("| asmcig |", "(44.3)", "energy, ASMCU / ASMCIG", "One sample of computation delay"):
        assert needle in text
