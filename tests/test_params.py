"""The parameter file: the shipped one loads; every mistake is one line naming file and key."""

from __future__ import annotations

import pytest

from control import DEFAULT_PARAMS_FILE
from twin.errors import ParameterError
from twin.params import load_params


def test_shipped_file_is_table_1():
    p = load_params()
    assert (p.plant["x1"].Je, p.plant["x1"].Be, p.plant["x1"].L, p.plant["x1"].Kmu) == (88.08, 467.2, 45.5, 124.76)
    assert (p.plant["x2"].Je, p.plant["x2"].Be, p.plant["x2"].L, p.plant["x2"].Kmu) == (97.9, 631.0, 54.8, 200.22)
    assert (p.plant["x1"].KE, p.plant["x1"].Z, p.plant["x1"].Pf) == (140.0, 10.0, 0.43)
    assert (p.plant["x2"].KE, p.plant["x2"].Z, p.plant["x2"].Pf) == (200.0, 15.0, 0.45)


def _edited(tmp_path, old, new):
    text = DEFAULT_PARAMS_FILE.read_text()
    assert old in text
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "message"), [
    ("velocity_bandwidth_hz = 150.0", "velocity_bandwith_hz = 150.0",
     r"\[cascade\] unknown key 'velocity_bandwith_hz'"),
    ("velocity_bandwidth_hz = 150.0", 'velocity_bandwidth_hz = "fast"',
     r"\[cascade\] velocity_bandwidth_hz must be a number"),
    ("velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = true", r"velocity_bandwidth_hz must be a number"),
    ("velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = -5.0", r"velocity_bandwidth_hz must be positive"),
    ("velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = nan",
     r"velocity_bandwidth_hz must be positive and finite"),
    ("Je = 88.08", "Je = 0", r"\[plant.x1\] Je must be positive"),
    ("Je = 88.08", "Jee = 88.08", r"\[plant.x1\] unknown key 'Jee'"),
    ("[plant.x2]", "[plant.x3]", r"unknown section \[plant.x3\]"),
    ("[cascade]", "[cascades]", r"unknown section \[cascades\]"),
    ("Je = 88.08", "Je = 88.08 +", r"not valid TOML"),
])
def test_bad_files_name_the_key(tmp_path, old, new, message):
    path = _edited(tmp_path, old, new)
    with pytest.raises(ParameterError, match=message) as info:
        load_params(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_key_and_file(tmp_path):
    path = _edited(tmp_path, "Kmu = 124.76", "")
    with pytest.raises(ParameterError, match=r"\[plant.x1\] missing key 'Kmu'"):
        load_params(path)
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_params(tmp_path / "absent.toml")


def test_a_copy_with_an_edit_takes_effect(tmp_path):
    path = _edited(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 80")
    assert load_params(path).cascade.velocity_bandwidth_hz == 80.0
