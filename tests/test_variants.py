"""The Fig. 16 plant variants in models/: Je and Be changed by exactly +-10 %, nothing else."""

from __future__ import annotations

import pytest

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
