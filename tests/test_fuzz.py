"""Fuzzing the loaders (hypothesis): any input loads to valid data or raises the project's own
error type, never anything else."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from control import DEFAULT_PARAMS_FILE
from twin.errors import TwinError
from twin.reference.trajectory import Trajectory, load_csv
from twin.sim.params import load_params

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**400, 10**400),
                    st.sampled_from(["", "x", "1e999", "-0", "0x10", "1_0", " 3 "]))


def _cell(value) -> str:
    return value if isinstance(value, str) else repr(value)


@st.composite
def valid_csv_texts(draw):
    """Well-formed trajectories (t, x1, x2 and some derivatives, small values, regular time),
    with one cell replaced by junk now and then."""
    names = ["t", "x1", "x2", *draw(st.lists(st.sampled_from(["v1", "v2", "a1", "a2"]), unique=True, max_size=4))]
    n = draw(st.integers(6, 60))
    dt = draw(st.sampled_from([1e-3, 2e-3, 1e-2]))
    cells = st.floats(-0.1, 0.1, allow_nan=False)
    rows = [[repr(k * dt)] + [repr(draw(cells)) for _ in names[1:]] for k in range(n)]
    if draw(st.booleans()):
        rows[draw(st.integers(0, n - 1))][draw(st.integers(0, len(names) - 1))] = _cell(draw(numbers))
    return "\n".join([",".join(names), *(",".join(r) for r in rows)])


@st.composite
def csv_texts(draw):
    """CSV-shaped texts: a header from the allowed and a few wrong names, rows of numbers
    and junk, times that are regular, jittered, repeated or reversed."""
    names = draw(st.lists(st.sampled_from(["t", "x1", "x2", "v1", "v2", "a1", "a2", "y", "T", ""]),
                          min_size=0, max_size=8))
    n = draw(st.integers(0, 40))
    dt = draw(st.sampled_from([1e-3, 1e-2, 0.05, 1e-300, -1e-3, 0.0]))
    rows = []
    for k in range(n):
        row = []
        for name in names:
            if name == "t" and draw(st.booleans()):
                row.append(repr(k * dt))
            else:
                row.append(_cell(draw(numbers)))
        if draw(st.integers(0, 20)) == 0:
            row = row[:-1]
        rows.append(",".join(row))
    return "\n".join([",".join(names), *rows])


def _load(loader, path, content):
    """Write ``content`` and load it: the result, or None if the loader raised the project's error."""
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    try:
        return loader(path)
    except TwinError:
        return None


def _check_loaded(tr: Trajectory | None) -> None:
    if tr is None:
        return
    t = np.linspace(0.0, tr.duration_s, 50)
    pos, _, _ = tr.sample(t)
    assert np.all(np.isfinite(pos)) and tr.duration_s > 0


@SETTINGS
@given(text=st.one_of(valid_csv_texts(), csv_texts(), st.text(max_size=300)))
def test_csv_loader_fuzz(tmp_path, text):
    _check_loaded(_load(load_csv, tmp_path / "fuzz.csv", text))


@SETTINGS
@given(data=st.binary(max_size=200))
def test_csv_loader_fuzz_bytes(tmp_path, data):
    _check_loaded(_load(load_csv, tmp_path / "fuzz.csv", data))


SHIPPED = DEFAULT_PARAMS_FILE.read_text().splitlines()


@st.composite
def mutated_params(draw):
    """The shipped parameter file with lines dropped, duplicated, swapped or edited."""
    lines = list(SHIPPED)
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["drop", "duplicate", "value", "key", "junk"]))
        if action == "drop":
            del lines[k]
        elif action == "duplicate":
            lines.insert(k, lines[k])
        elif action == "value" and "=" in lines[k]:
            key = lines[k].split("=")[0]
            value = draw(st.one_of(st.floats(allow_nan=True), st.integers(-10**400, 10**400),
                                   st.sampled_from(['"text"', "true", "[1, 2]", "{}", "-1", "0", "inf", "nan",
                                                    '"nominal"', '"literal"', "1e400"])))
            lines[k] = f"{key}= {value if isinstance(value, str) else repr(value).replace('inf', 'inf')}"
        elif action == "key" and "=" in lines[k]:
            lines[k] = draw(st.sampled_from(["lam", "K", "kbar2", "eps "])) + " =" + lines[k].split("=", 1)[1]
        else:
            lines.insert(k, draw(st.text(max_size=20)))
    return "\n".join(lines)


@SETTINGS
@given(text=st.one_of(mutated_params(), st.text(max_size=200)))
def test_params_loader_fuzz(tmp_path, text):
    params = _load(load_params, tmp_path / "params.toml", text)
    if params is None:
        return
    for axis in params.plant.values():
        assert all(math.isfinite(v) and v > 0 for v in (axis.Je, axis.Be, axis.L, axis.Kmu))
    assert params.smc.kbar * params.smc.e_max <= 700.0
