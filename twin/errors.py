"""The twin's own exception types.

Every problem a user can cause (a bad file, a bad option, a model that breaks the contract)
raises a :class:`TwinError` subclass whose message is one line naming the file, key or value.
The CLI prints that line and exits with status 2; anything else is a bug and keeps its traceback.
"""


class TwinError(Exception):
    """Base class of every error the twin reports to a user as one line."""


class ModelError(TwinError):
    """The MJCF does not load, or does not meet the feed-drive contract."""


class TrajectoryError(TwinError):
    """A reference trajectory is unknown or malformed."""


class ExcitationError(TwinError):
    """An open-loop excitation (a current profile, ``--excitation``) is unreadable or malformed."""


class LogError(TwinError):
    """A drive's log (``python -m twin.identify LOG.csv``) is unreadable, malformed or does not excite the axes."""


class ParameterError(TwinError):
    """A parameter file or value is invalid."""


class SimulationError(TwinError):
    """The simulation became unstable (NaN, MuJoCo warning) during a run."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that a run ends the same clean way (recordings finished)."""

    signal_name = "SIGTERM"
