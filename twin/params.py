"""Load the controllers' parameter file (TOML) with a one-line error for every mistake."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from control import DEFAULT_PARAMS_FILE, CascadeTuning, ControlParams, NominalAxis
from twin.errors import ParameterError
from twin.plant import AXES


def _section(cls: type, table: Any, where: str, source: str):
    """Build dataclass ``cls`` from a TOML table: every key known, every value a positive number."""
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: [{where}] must be a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in table:
        if key not in fields:
            raise ParameterError(f"{source}: [{where}] unknown key '{key}' (expected one of: {', '.join(fields)})")
    values = {}
    for name, f in fields.items():
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ParameterError(f"{source}: [{where}] missing key '{name}'")
            continue
        value = table[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{source}: [{where}] {name} must be a number, got {value!r}")
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{source}: [{where}] {name} must be positive and finite, got {value!r}")
        values[name] = float(value)
    return cls(**values)


def load_params(path: str | Path | None = None) -> ControlParams:
    """Read a parameter file (default: the shipped ``control/params.toml``).

    Raises:
        ParameterError: the file is missing, is not TOML, or has an unknown, missing,
            mistyped or non-positive value; the message names the file and the key.
    """
    path = Path(path) if path is not None else DEFAULT_PARAMS_FILE
    source = str(path)
    try:
        with path.open("rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise ParameterError(f"{source}: cannot read parameter file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None

    known = {"plant", "cascade"}
    for key in doc:
        if key not in known:
            raise ParameterError(f"{source}: unknown section [{key}] (expected one of: {', '.join(sorted(known))})")
    plant = doc.get("plant")
    if not isinstance(plant, dict):
        raise ParameterError(f"{source}: missing section [plant] (the nominal Table 1 values per axis)")
    for key in plant:
        if key not in AXES:
            raise ParameterError(f"{source}: unknown section [plant.{key}] (axes are {', '.join(AXES)})")
    for axis in AXES:
        if axis not in plant:
            raise ParameterError(f"{source}: missing section [plant.{axis}]")
    return ControlParams(
        plant={axis: _section(NominalAxis, plant[axis], f"plant.{axis}", source) for axis in AXES},
        cascade=_section(CascadeTuning, doc.get("cascade", {}), "cascade", source))
