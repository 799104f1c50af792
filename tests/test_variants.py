"""The Fig. 16 plant variants in models/: Je and Be changed by exactly +-10 %, nothing else."""

from __future__ import annotations

import pytest

from twin.errors import ParameterError
from twin.plant.factors import apply_plant_factors, check_values
from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive
from twin.plant.model_files import VARIANTS, variant_path, variant_xml

NOMINAL = FeedDrive(DEFAULT_MODEL).params


@pytest.mark.parametrize("name", list(VARIANTS))
def test_variant_changes_only_je_and_be(name):
    """The lumped Je and Be the plant derives are the nominal ones times the variant's factors; L, Kmu,
    KE, Z, Pf and the lead are those of the shipped model."""
    je_factor, be_factor = VARIANTS[name]
    assert {round(abs(f - 1.0), 12) for f in (je_factor, be_factor)} == {0.1}
    for got, nominal in zip(FeedDrive(variant_path(name)).params, NOMINAL):
        assert got.Je == pytest.approx(je_factor * nominal.Je, rel=1e-12)
        assert got.Be == pytest.approx(be_factor * nominal.Be, rel=1e-12)
        for attr in ("L", "Kmu", "KE", "Z", "Pf", "lead_m", "current_limit_A", "travel_m"):
            assert getattr(got, attr) == getattr(nominal, attr), attr


@pytest.mark.parametrize("name", list(VARIANTS))
def test_committed_variant_is_up_to_date(name):
    """Each committed file is what scripts/make_variants.py writes from the shipped model now."""
    assert variant_path(name).read_text() == variant_xml(name)


def _varied(name: str, factor: float):
    plant = FeedDrive(DEFAULT_MODEL)
    apply_plant_factors(plant.model, {name: factor})
    plant.model_changed()
    return plant.params


@pytest.mark.parametrize(("factor", "scaled"), [("inertia", "Je"), ("damping", "Be"), ("friction", "L")])
def test_a_lumped_factor_scales_its_table_1_value_exactly(factor, scaled):
    """The sweep factors that name a Table 1 quantity scale it by exactly the factor, nothing else."""
    for got, nominal in zip(_varied(factor, 1.1), NOMINAL):
        assert getattr(got, scaled) == pytest.approx(1.1 * getattr(nominal, scaled), rel=1e-12)
        for attr in {"Je", "Be", "L", "Kmu"} - {scaled}:
            assert getattr(got, attr) == pytest.approx(getattr(nominal, attr), rel=1e-12), attr


def test_the_carriage_and_rotor_factors_split_je():
    """Je = the rotor's inertia reflected through the screw + the carriage + what rides on it (axis 1
    carries axis 2's motor): each factor changes its own share, and the shares add up to at most Je."""
    carriage, rotor = _varied("carriage_mass", 2.0), _varied("rotor_inertia", 2.0)
    for c, r, nominal in zip(carriage, rotor, NOMINAL):
        assert nominal.Je < c.Je < 2 * nominal.Je and nominal.Je < r.Je < 2 * nominal.Je
        assert r.Je - nominal.Je > c.Je - nominal.Je        # the rotors dominate Je (lead 10 mm)
        assert (c.Je - nominal.Je) + (r.Je - nominal.Je) <= nominal.Je * (1 + 1e-12)


def test_the_former_mass_factor_is_refused_by_name():
    with pytest.raises(ParameterError, match="'mass' is now carriage_mass"):
        check_values({"mass": 1.1}, ())
