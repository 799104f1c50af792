"""Shared fixtures (helpers.py holds the shared functions)."""

from __future__ import annotations

import pytest

from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive


@pytest.fixture(scope="session")
def plant() -> FeedDrive:
    return FeedDrive(DEFAULT_MODEL)
