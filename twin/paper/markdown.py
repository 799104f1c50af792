"""Markdown reports written by the scripts: every number in them comes from the run that wrote them."""

from __future__ import annotations

import platform
from collections.abc import Sequence
from pathlib import Path

import mujoco

DOCS = Path(__file__).resolve().parents[2] / "docs"
"""The repository's docs/, where the scripts' reports live (twin.reproduce writes there only when told
``--out docs``: an installed package has no docs/ to write into)."""


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Lines of a Markdown table."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in rows)]


def provenance(command: str) -> str:
    """One line saying which command and software produced a report."""
    return (f"Produced by `{command}` with MuJoCo {mujoco.__version__}, Python {platform.python_version()}, "
            f"{platform.machine()}.")


def write_report(path: Path, lines: Sequence[str]) -> None:
    """Write the report and echo it to stdout."""
    text = "\n".join(lines)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text if text.endswith("\n") else text + "\n")
    print(text)
