"""Recording files written under a temporary name and moved into place only when complete.

A recording that fails (a full disk, a deleted folder, a killed writer) must leave no truncated
file that Rerun or an MCAP reader would reject, and must not have replaced a good recording of an
earlier run; two runs writing one path must each leave a whole file. So a recorder writes
``.NAME.PID.part`` beside ``NAME`` and renames it over ``NAME`` when the file is finished (a rename
is atomic within a folder), or removes it when it is not. A process killed outright (SIGKILL) can
leave its ``.part`` file behind, never a broken ``NAME``. ``/dev/null`` is written directly.
"""

from __future__ import annotations

import os
from pathlib import Path


def is_devnull(path: str | Path) -> bool:
    """Whether ``path`` is /dev/null (or a name of it): the one output that is not a regular file, written
    directly, and that several outputs may share."""
    return os.path.realpath(path) == os.devnull


def staging_path(final: Path, pid: int | None = None) -> Path:
    """Where the process ``pid`` (this one by default) writes ``final`` until it is complete."""
    if is_devnull(final):
        return final
    return final.with_name(f".{final.name}.{os.getpid() if pid is None else pid}.part")


class StagedFile:
    """One output file: written at :attr:`temp`, then :meth:`commit`-ted or :meth:`discard`-ed.

    Args:
        final: the path the user asked for.
    """

    def __init__(self, final: str | Path):
        self.final = Path(final)
        self.temp = staging_path(self.final)
        self.disk_was_full = False
        """Whether the disk was full when the file was discarded (the writers' errors often do not say)."""

    def commit(self) -> None:
        """The file is complete: move it into place (with the user's umask, as any new file)."""
        if self.temp != self.final:
            os.replace(self.temp, self.final)

    def discard(self) -> None:
        """The file cannot be completed: remove what was written (the final path is left as it was)."""
        if self.temp != self.final:
            self.disk_was_full = disk_full(self.final.parent)
            self.temp.unlink(missing_ok=True)


def disk_full(folder: Path) -> bool:
    """Whether the file system of ``folder`` has (almost) no space left for this user."""
    try:
        fs = os.statvfs(folder)
    except OSError:
        return False
    return fs.f_bavail * fs.f_frsize < 64 * 1024


def discard_staged(finals, pid: int) -> None:
    """Remove the files the process ``pid`` was writing for ``finals`` (it died before finishing them)."""
    for final in finals:
        if final is not None and not is_devnull(final):
            staging_path(Path(final), pid).unlink(missing_ok=True)
