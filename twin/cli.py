"""What the command-line tools share: one-line errors, exit statuses, the run's conditions as
options, and output files written safely."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import stat
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from control.params import DEFAULT_PARAMS_FILE
from control.smc import REFERENCE_INPUTS, SWITCHING_FACTORS
from twin.errors import SimulationError, Terminated, TwinError
from twin.plant.feed_drive import AXES, DEFAULT_MODEL
from twin.plant.profiles import PROFILES
from twin.record.staging import is_devnull
from twin.reference.scenarios import DEFAULT_SCENARIO, SCENARIOS
from twin.reference.trajectory import NAMED
from twin.startup import EXIT_SIGNAL, stdout_gone

_UNSIGNED = r"(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
NEGATIVE_NUMBERS = re.compile(rf"^-{_UNSIGNED}(,-?{_UNSIGNED})*$")
"""A command-line word that is a negative number or a comma-separated list starting with one."""

EXIT_USAGE = 2
"""Exit status of every user error (bad option, file, model, parameter)."""
EXIT_RUN_FAILED = 1
"""Exit status of a run that diverged."""


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (no usage dump), options are never abbreviated, and a
    value that is a list of numbers starting with a negative one (``--disturbance -30,-20``, ``-1.5e1``)
    is a value, not an unknown option: argparse's own test of a negative number (its private
    ``_negative_number_matcher``, replaced here) knows only ``-30`` and ``-1.5``."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, allow_abbrev=False, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBERS

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def positive(unit: str):
    """argparse type: a positive, finite number in ``unit``."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number ({unit})") from None
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"must be a positive, finite number ({unit}), got '{text}'")
        return value
    return parse


def forces(text: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not N or N,N (newtons)") from None
    if len(values) == 1:
        values = values * len(AXES)
    if len(values) != len(AXES) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"'{text}' must be one force or {len(AXES)} finite forces in N")
    return values


def integer(lowest: int, highest: int | None = None, what: str = "an integer"):
    """argparse type: an integer from ``lowest`` (to ``highest``), named ``what`` in the error."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not {what}") from None
        if value < lowest or (highest is not None and value > highest):
            bound = f"{lowest} to {highest}" if highest is not None else f">= {lowest}"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value
    return parse


port = integer(1, 65535, "a port number")
"""argparse type of a TCP port."""
seed = integer(0)
"""argparse type of a seed."""


def add_condition_arguments(p: argparse.ArgumentParser) -> None:
    """The options that set a run's conditions (everything of twin.sim.simulation.RunConfig but the
    controller): scenario, model, trajectory, duration, disturbance, gains, readings, profile, seed."""
    p.add_argument("--scenario", choices=list(SCENARIOS), default=DEFAULT_SCENARIO,
                   help="; ".join(f"{s.name}: {s.description}" for s in SCENARIOS.values())
                        + " (default: %(default)s)")
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL, metavar="FILE",
                   help="MJCF of the plant (default: models/feed_drive_xy.xml)")
    p.add_argument("--trajectory", default=None, metavar="NAME|FILE.csv",
                   help=f"reference: {', '.join(NAMED)}, or a CSV with columns t,x1,x2[,v1,v2,a1,a2] "
                        "(default: the scenario's)")
    p.add_argument("--duration", type=positive("seconds"), default=None, metavar="S",
                   help="simulated time in s (default: the trajectory's; past its end the reference holds)")
    p.add_argument("--disturbance", type=forces, default=None, metavar="N[,N]",
                   help="external disturbance d per axis in N, eq. (3) sign (default: the scenario's)")
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="gain table of the sliding-mode controllers: sim (Table 2), experiment (Table 3) "
                        "(default: the scenario's)")
    p.add_argument("--reference-input", choices=REFERENCE_INPUTS, default=None,
                   help="reading of the reference model's input, eq. (6) (default: the parameter file's, nominal)")
    p.add_argument("--switching-factor", type=float, choices=SWITCHING_FACTORS, default=None,
                   help="reading of eq. (20): 3 as printed, 1 as in the proof (default: the parameter file's, 3)")
    p.add_argument("--profile", choices=list(PROFILES), default=None,
                   help="measurement and drive: ideal (exact encoder, instant current) or realistic "
                        "(17-bit encoder, differentiated velocity, current loop, noise) "
                        "(default: the scenario's)")
    p.add_argument("--delay-steps", type=int, choices=(0, 1), default=None,
                   help="computation delay: 1 applies the command computed from sample k at k+1 "
                        "(default: the profile's, 0)")
    p.add_argument("--seed", type=seed, default=0, metavar="N", help="seed of every random source (default: 0)")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="controller parameters: a TOML file of the keys you change, layered on the shipped "
                        "control/params.toml (default: the shipped file)")


def condition_fields(args: argparse.Namespace) -> dict:
    """The RunConfig fields that :func:`add_condition_arguments`' options set."""
    return {"scenario": args.scenario, "model": args.model, "trajectory": args.trajectory,
            "duration_s": args.duration, "disturbance_N": args.disturbance, "preset": args.preset,
            "reference_input": args.reference_input, "switching_factor": args.switching_factor,
            "profile": args.profile, "delay_steps": args.delay_steps, "seed": args.seed, "params": args.params}


def _finite(value):
    """JSON has no NaN or Inf: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def _kind(mode: int) -> str:
    """What a file that is not a regular file is, in words."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a pipe (FIFO)"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return kind
    return "not a regular file"


def check_distinct_outputs(outputs: dict[str, Path | None], inputs: dict[str, Path | None] | None = None) -> None:
    """Refuse inputs that are not regular files, two output options naming one file, and an output
    naming one of the run's input files (raises TwinError), before anything is read or written.

    Files are compared by identity (device and inode), so a symlink or a hard link to an input is
    caught as the input itself. An input that is a pipe, a device or a directory is refused: the twin
    reads its inputs more than once (a pipe would be empty the second time, a device endless) and
    must never wait on one.

    Args:
        outputs: option (as the user typed it) -> the file it writes, or None.
        inputs: option -> the file it reads (the model, parameter file, trajectory CSV, excitation),
            or None; a missing input is left to its loader's message.
    """
    read: dict[tuple[int, int], str] = {}
    for option, path in (inputs or {}).items():
        if path is None:
            continue
        try:
            info = os.stat(path)
        except OSError:
            continue
        if not stat.S_ISREG(info.st_mode):
            raise TwinError(f"{option} {path}: is {_kind(info.st_mode)}, not a regular file; save it to a file "
                            "first (the twin reads its inputs more than once)")
        read.setdefault((info.st_dev, info.st_ino), option)
    seen: dict[object, str] = {}
    for option, path in outputs.items():
        if path is None or is_devnull(path):     # /dev/null may take several
            continue
        try:
            info = os.stat(path)
            key: object = (info.st_dev, info.st_ino)
        except OSError:
            key = os.path.realpath(path)
        if key in read:
            raise TwinError(f"{option} names {path}, the input file of {read[key]}; writing it would overwrite "
                            "the input: choose another file")
        if key in seen:
            raise TwinError(f"{seen[key]} and {option} name the same file {path}; give each its own")
        seen[key] = option


def condition_inputs(args: argparse.Namespace) -> dict[str, Path | None]:
    """The input files that :func:`add_condition_arguments`' options read (for check_distinct_outputs):
    the model, the parameter file (the shipped one by default) and a CSV trajectory."""
    trajectory = args.trajectory
    return {"--model": args.model, "--params": args.params or DEFAULT_PARAMS_FILE,
            "--trajectory": Path(trajectory) if trajectory and trajectory not in NAMED else None}


def check_output_path(path: Path) -> None:
    """Refuse, before anything runs, an output path that cannot be written (raises TwinError).

    Missing parent directories are fine (they are created). A symbolic link is refused, dangling or
    not: an output is never written through a link (name the link's target to write there). So is
    anything else that is not a regular file (a directory, a pipe, a device) but /dev/null. The file
    itself is opened once for writing, without truncating what is there, and removed again if it
    did not exist.
    """
    if path.is_symlink():
        target = os.readlink(path)
        state = "a symbolic link" if path.exists() else "a dangling symbolic link"
        raise TwinError(f"{path}: is {state} (to {target}); outputs are never written through a link: "
                        "name the file itself")
    if is_devnull(path):
        return
    if path.exists() and not path.is_file():
        raise TwinError(f"{path}: is {_kind(path.stat().st_mode)}, not a file; an output must be a regular "
                        "file (or /dev/null)")
    parent = next((p for p in path.parents if p.exists()), Path("."))
    if not parent.is_dir():
        raise TwinError(f"{path}: {parent} is not a directory")
    if not os.access(parent, os.W_OK):
        raise TwinError(f"{path}: directory {parent} is not writable")
    if path.parent.exists():
        existed = path.exists()
        try:
            with path.open("a"):
                pass
        except OSError as exc:
            raise TwinError(f"{path}: cannot write ({exc.strerror or exc})") from None
        if not existed:
            path.unlink()


def write_json_atomic(path: Path, payload: dict) -> None:
    """Write JSON (NaN and Inf as null) so that a reader never sees a half-written file."""
    write_atomic(path, json.dumps(_finite(payload), indent=2, allow_nan=False) + "\n")


def write_atomic(path: Path, content: str | bytes) -> None:
    """Write a file so that a reader never sees it half-written.

    A regular file is replaced atomically (a temporary file renamed over it, with the usual
    permissions); anything else that already exists there (a device, a FIFO, a symlink's
    target) is written in place, never replaced.
    """
    mode = "wb" if isinstance(content, bytes) else "w"
    if path.exists() and not (path.is_file() and not path.is_symlink()):
        with path.open(mode) as fh:
            fh.write(content)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(content)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def raise_terminated(signum, frame):
    raise Terminated()


def command_signals() -> Callable[[], None]:
    """Make SIGTERM end a command as Ctrl-C does (twin.errors.Terminated) and Ctrl-C raise
    KeyboardInterrupt; return the function that puts both handlers back.

    A shell starts background jobs with SIGINT ignored, and Python then keeps it ignored: this makes
    `kill -INT` (and Ctrl-C) end a command wherever it was started.
    """
    previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, raise_terminated),
                signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler)}

    def restore() -> None:          # both: a Ctrl-C after the command's work is the start-up handler's again
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return restore


def guarded(prog: str, body: Callable[[], int], interrupted: str = "") -> int:
    """Run a command's ``body`` with the signals of :func:`command_signals`: a SimulationError is one line
    and exit 1, any other TwinError one line and exit 2, Ctrl-C or SIGTERM one line (``interrupted`` added
    to it) and exit 130 or 143; otherwise ``body``'s own exit status."""
    restore_signals = command_signals()
    try:
        return body()
    except BrokenPipeError:           # the reader of stdout left (| head): the work is done, not an error
        stdout_gone()
        return 0
    except SimulationError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except TwinError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        name = getattr(exc, "signal_name", "SIGINT")
        print(f"{prog}: interrupted by {name}{interrupted}", file=sys.stderr)
        return EXIT_SIGNAL[name]
    finally:
        restore_signals()

