"""What the tests share: the repository, the shipped parameters, MJCF and parameter-file variants, and
runners of the command lines as a user runs them."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

from control import DEFAULT_PARAMS_FILE
from twin.plant.feed_drive import DEFAULT_MODEL
from twin.sim.params import load_params

REPO = Path(__file__).resolve().parent.parent
PARAMS = load_params()
"""The shipped control/params.toml: Table 1 (``PARAMS.plant``), Tables 2 and 3 (``PARAMS.presets``)."""


def cli(module: str, *args: str, cwd: Path | None = None, timeout: float = 300,
        **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m <module> args`` in a subprocess, as a user would (text output captured)."""
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          cwd=cwd or REPO, timeout=timeout, **kwargs)


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m twin.run args``."""
    return cli("twin.run", *args, cwd=cwd, timeout=timeout)


def script(name: str, *args: str) -> subprocess.CompletedProcess:
    """Run ``python scripts/<name> args``; it must succeed."""
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / name), *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc


def model_variant(tmp_path: Path, edit: Callable[[ET.Element], None], name: str = "variant.xml") -> Path:
    """Write a copy of the shipped model after ``edit(root)`` changed its XML tree."""
    tree = ET.parse(DEFAULT_MODEL)
    edit(tree.getroot())
    path = tmp_path / name
    tree.write(path)
    return path


def set_attributes(tag: str, name: str, **attributes: str) -> Callable[[ET.Element], None]:
    """An MJCF edit: set ``attributes`` on the ``tag`` element named ``name``."""
    def edit(root: ET.Element) -> None:
        for element in root.iter(tag):
            if element.get("name") == name:
                element.attrib.update(attributes)
    return edit


def drop_element(tag: str, name: str) -> Callable[[ET.Element], None]:
    """An MJCF edit: remove the ``tag`` element named ``name``."""
    def edit(root: ET.Element) -> None:
        for parent in root.iter():
            for element in list(parent):
                if element.tag == tag and element.get("name") == name:
                    parent.remove(element)
    return edit


def params_variant(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of the shipped parameter file with its first ``old`` replaced by ``new``, as a user edits it."""
    text = DEFAULT_PARAMS_FILE.read_text()
    assert old in text
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1))
    return path
