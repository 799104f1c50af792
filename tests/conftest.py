"""Shared fixtures: the shipped model, MJCF variants and a CLI runner."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from control import DEFAULT_PARAMS_FILE
from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def plant() -> FeedDrive:
    return FeedDrive(DEFAULT_MODEL)


def model_variant(tmp_path: Path, edit, name: str = "variant.xml") -> Path:
    """Write a copy of the shipped model after ``edit(root)`` changed its XML tree."""
    tree = ET.parse(DEFAULT_MODEL)
    edit(tree.getroot())
    path = tmp_path / name
    tree.write(path)
    return path


def params_variant(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of the shipped parameter file with its first ``old`` replaced by ``new``, as a user edits it."""
    text = DEFAULT_PARAMS_FILE.read_text()
    assert old in text
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``python -m twin.run`` in a subprocess, as a user would."""
    return subprocess.run([sys.executable, "-m", "twin.run", *args], capture_output=True, text=True,
                          cwd=cwd or REPO, timeout=timeout)
