"""Load the controllers' parameter file (TOML) with a one-line error for every mistake."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from control import DEFAULT_PARAMS_FILE, CascadeTuning, ControlParams, NominalAxis
from control.smc import Readings, SMCConstants, SMCGains
from twin.errors import ParameterError
from twin.plant.feed_drive import AXES

MAX_COSH_ARGUMENT = 700.0
"""cosh overflows a double beyond about 710."""


def _key(f: dataclasses.Field) -> str:
    return f.metadata.get("key", f.name)


def _value(f: dataclasses.Field, value: Any, where: str, source: str):
    """Check one value: one of the field's choices, else a positive finite number."""
    name = _key(f)
    choices = f.metadata.get("choices")
    if choices is not None:
        numeric = all(isinstance(c, float) for c in choices)
        ok = (not isinstance(value, bool) and isinstance(value, (int, float)) and value in choices) \
            if numeric else (isinstance(value, str) and value in choices)
        if not ok:
            allowed = ", ".join(f"{c:g}" if numeric else f'"{c}"' for c in choices)
            raise ParameterError(f"{source}: [{where}] {name} must be one of {allowed}, got {value!r}")
        return float(value) if numeric else value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{source}: [{where}] {name} must be a number, got {value!r}")
    number = float(value) if isinstance(value, float) or abs(value) < 2**1023 else math.inf
    if not (math.isfinite(number) and number > 0):
        raise ParameterError(f"{source}: [{where}] {name} must be positive and finite, got {value!r}")
    return number


def _table(table: Any, where: str, source: str) -> dict:
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: [{where}] must be a table")
    return table


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read parameter file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None


def _layered(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` on top: tables merge key by key, any other value replaces (a table
    given as a plain value stays wrong, for the checks to name)."""
    out = dict(base)
    for key, value in changes.items():
        out[key] = _layered(base[key], value) if isinstance(value, dict) and isinstance(base.get(key), dict) \
            else value
    return out


def _sections(classes: tuple[type, ...], table: Any, where: str, source: str) -> tuple:
    """Build the dataclasses ``classes`` from one TOML table; every key must belong to one of them."""
    table = _table(table, where, source)
    fields = [(cls, f) for cls in classes for f in dataclasses.fields(cls)]
    known = [_key(f) for _, f in fields]
    for key in table:
        if key not in known:
            raise ParameterError(f"{source}: [{where}] unknown key '{key}' (expected one of: {', '.join(known)})")
    built = []
    for cls in classes:
        values = {}
        for f in dataclasses.fields(cls):
            if _key(f) in table:
                values[f.name] = _value(f, table[_key(f)], where, source)
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ParameterError(f"{source}: [{where}] missing key '{_key(f)}'")
        built.append(cls(**values))
    return tuple(built)


def _per_axis(cls: type, table: Any, where: str, source: str) -> dict:
    """``[where.x1]``, ``[where.x2]`` -> axis name -> dataclass."""
    table = _table(table, where, source)
    for key in table:
        if key not in AXES:
            raise ParameterError(f"{source}: unknown section [{where}.{key}] (axes are {', '.join(AXES)})")
    for axis in AXES:
        if axis not in table:
            raise ParameterError(f"{source}: missing section [{where}.{axis}]")
    return {axis: _sections((cls,), table[axis], f"{where}.{axis}", source)[0] for axis in AXES}


def load_params(path: str | Path | None = None) -> ControlParams:
    """Read a parameter file (default: the shipped ``control/params.toml``).

    A user's file holds only the keys it changes: it is layered on the shipped file (its tables
    merge into the shipped ones, key by key; its values replace theirs), and the result is checked
    key by key as a whole file would be, with the user's file named in every message. A file that
    repeats every key (such as control/calibrated/*.toml) simply replaces them all.

    Raises:
        ParameterError: the file is missing, is not TOML, or has an unknown, mistyped or
            non-positive value (or, in the shipped file, a missing one); the message names the
            file and the key.
    """
    path = Path(path) if path is not None else DEFAULT_PARAMS_FILE
    source = str(path)
    doc = _read_toml(path)
    if path.resolve() != DEFAULT_PARAMS_FILE.resolve():
        doc = _layered(_read_toml(DEFAULT_PARAMS_FILE), doc)
    known = ("plant", "cascade", "smc", "preset", "plugin")
    for key in doc:
        if key not in known:
            raise ParameterError(f"{source}: unknown section [{key}] (expected one of: {', '.join(known)})")
    for key in ("plant", "smc", "preset"):
        if key not in doc:
            raise ParameterError(f"{source}: missing section [{key}]")
    smc, readings = _sections((SMCConstants, Readings), doc["smc"], "smc", source)
    if smc.kbar * smc.e_max > MAX_COSH_ARGUMENT:
        raise ParameterError(f"{source}: [smc] kbar*e_max = {smc.kbar * smc.e_max:g} overflows cosh in eq. (8); "
                             f"keep it below {MAX_COSH_ARGUMENT:g}")
    presets = {name: _per_axis(SMCGains, table, f"preset.{name}", source)
               for name, table in _table(doc["preset"], "preset", source).items()}
    if not presets:
        raise ParameterError(f"{source}: [preset] defines no preset (expected e.g. [preset.sim.x1])")
    return ControlParams(
        plant=_per_axis(NominalAxis, doc["plant"], "plant", source),
        cascade=_sections((CascadeTuning,), doc.get("cascade", {}), "cascade", source)[0],
        smc=smc, readings=readings, presets=presets, plugin=_plugin(doc.get("plugin", {}), source))


def _plugin(table: Any, source: str) -> dict[str, float]:
    """``[plugin]``: a plug-in controller's parameters, name -> finite number (which names it declares is
    checked when it is built: control.plugins)."""
    table = _table(table, "plugin", source)
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"{source}: [plugin] {name} must be a finite number, got {value!r}")
    return {name: float(value) for name, value in table.items()}
