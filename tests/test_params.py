"""The parameter file: the shipped one loads; every mistake is one line naming file and key."""

from __future__ import annotations

import dataclasses

import pytest
from helpers import params_variant

from twin.errors import ParameterError
from twin.sim.params import load_params


def test_shipped_presets_are_tables_2_and_3():
    p = load_params()
    sim, exp = p.presets["sim"], p.presets["experiment"]
    for axis in ("x1", "x2"):
        assert (sim[axis].lam, sim[axis].k, sim[axis].alpha, sim[axis].gamma, sim[axis].rho, sim[axis].beta,
                sim[axis].delta) == (510.0, 1000.0, 10.0, 1.5, 3.0, 5.0, 0.1)
        assert (exp[axis].lam, exp[axis].alpha, exp[axis].gamma, exp[axis].rho, exp[axis].beta,
                exp[axis].delta, exp[axis].lam_ig) == (1200.0, 10.0, 1.5, 2.0, 5.0, 0.1, 2000.0)
    assert p.readings.reference_input == "nominal" and p.readings.switching_factor == 3.0


def test_shipped_file_is_table_1():
    p = load_params()
    assert (p.plant["x1"].Je, p.plant["x1"].Be, p.plant["x1"].L, p.plant["x1"].Kmu) == (88.08, 467.2, 45.5, 124.76)
    assert (p.plant["x2"].Je, p.plant["x2"].Be, p.plant["x2"].L, p.plant["x2"].Kmu) == (97.9, 631.0, 54.8, 200.22)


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
    ("lambda = 510.0      #", "lambda = -510.0      #", r"\[preset.sim.x1\] lambda must be positive"),
    ("lambda = 510.0      #", "lamda = 510.0      #", r"\[preset.sim.x1\] unknown key 'lamda'"),
    ("rho = 3.0           #", "rho = 0.0           #", r"\[preset.sim.x1\] rho must be positive"),
    ("eps = 3.8147e-4", "eps = 0", r"\[smc\] eps must be positive"),
    ("xi = 1.3e6", "xi = [1.3e6]", r"\[smc\] xi must be a number"),
    ('reference_input = "nominal"', 'reference_input = "plant"',
     r'\[smc\] reference_input must be one of "nominal", "literal"'),
    ("switching_factor = 3 ", "switching_factor = 2 ", r"\[smc\] switching_factor must be one of 3, 1, got 2"),
    ("[preset.experiment.x2]", "[preset.experiment.x3]", r"unknown section \[preset.experiment.x3\]"),
    ("[smc]", "[sliding]", r"unknown section \[sliding\]"),
])
def test_bad_files_name_the_key(tmp_path, old, new, message):
    path = params_variant(tmp_path, old, new)
    with pytest.raises(ParameterError, match=message) as info:
        load_params(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_key_left_out_comes_from_the_shipped_file(tmp_path):
    path = params_variant(tmp_path, "Kmu = 124.76", "")
    assert load_params(path) == load_params()
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_params(tmp_path / "absent.toml")


def test_a_file_of_only_the_changed_keys_is_layered_on_the_shipped_one(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[smc]\nkbar = 5000.0\n\n[preset.sim.x2]\nlambda = 1500.0\n")
    mine, shipped = load_params(path), load_params()
    assert mine.smc.kbar == 5000.0 and mine.presets["sim"]["x2"].lam == 1500.0
    assert mine.presets["sim"]["x1"] == shipped.presets["sim"]["x1"] and mine.plant == shipped.plant
    assert dataclasses.replace(mine.smc, kbar=shipped.smc.kbar) == shipped.smc


@pytest.mark.parametrize(("text", "message"), [
    ("[smc]\nkbr = 1.0\n", r"\[smc\] unknown key 'kbr'"),
    ("[smc]\nkbar = -1.0\n", r"\[smc\] kbar must be positive"),
    ("smc = 3\n", r"\[smc\] must be a table"),
    ("[preset.mine.x1]\nlambda = 1.0\n", r"missing section \[preset.mine.x2\]"),
])
def test_a_layered_file_is_checked_key_by_key_and_named(tmp_path, text, message):
    path = tmp_path / "mine.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=message) as info:
        load_params(path)
    assert str(info.value).startswith(str(path))


def test_a_copy_with_an_edit_takes_effect(tmp_path):
    path = params_variant(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 80")
    assert load_params(path).cascade.velocity_bandwidth_hz == 80.0
