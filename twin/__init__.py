"""The feed-drive digital twin: MuJoCo plant, sensing, drive, closed loop, recording, CLI."""

import sys

if sys.argv[:1] == ["-m"]:     # `python -m twin.<command>` is locating its module: a command starts
    from twin.startup import end_on_signals

    end_on_signals()           # before the imports below (half a second): a Ctrl-C there is one line

from twin.record.gl import choose_backend

choose_backend()   # before anything imports mujoco

try:
    import mujoco  # noqa: F401 - reads MUJOCO_GL now
except RuntimeError as exc:    # MuJoCo refuses an unknown MUJOCO_GL at import: say so in one line
    if "MUJOCO_GL" not in str(exc):
        raise
    sys.stderr.write(f"twin: error: {exc} (unset it, or use egl, osmesa or glfw)\n")
    raise SystemExit(2) from None

# The Python API (twin/api.py), imported when first used: `import twin` loads no simulator. Names
# that are no submodule's: `import twin.run` would replace an attribute `twin.run`.
_API = ("Result", "RunConfig", "TwinError", "config", "simulate", "simulate_many", "variants")
__all__ = list(_API)


def __getattr__(name: str):
    if name == "TwinError":
        from twin.errors import TwinError

        return TwinError
    if name in _API:
        from twin import api

        return getattr(api, name)
    raise AttributeError(f"module 'twin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
