"""Contouring errors: radial deviation and the distance to a sampled path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive
from twin.reference.contour import path_distance_m, radial_error_m
from twin.reference.trajectory import (
    CIRCLE_CENTRE_M,
    CIRCLE_FEED_M_S,
    CIRCLE_RADIUS_M,
    CIRCLE_RAMP_S,
    check_within_travel,
    circle_arc,
    get_trajectory,
)


def test_contour_error_of_a_circle_is_the_radial_error():
    """Points off a 1 um-sampled circle: the distance to the polyline equals |r - R| within 0.01 nm."""
    rng = np.random.default_rng(0)
    theta = np.linspace(0.0, 2 * math.pi, round(2 * math.pi * CIRCLE_RADIUS_M / 1e-6))
    path = np.c_[CIRCLE_CENTRE_M[0] + CIRCLE_RADIUS_M * np.cos(theta),
                 CIRCLE_CENTRE_M[1] + CIRCLE_RADIUS_M * np.sin(theta)]
    phi, dr = rng.uniform(0, 2 * math.pi, 500), rng.uniform(-5e-6, 5e-6, 500)
    pts = np.c_[CIRCLE_CENTRE_M[0] + (CIRCLE_RADIUS_M + dr) * np.cos(phi),
                CIRCLE_CENTRE_M[1] + (CIRCLE_RADIUS_M + dr) * np.sin(phi)]
    np.testing.assert_allclose(radial_error_m(pts, CIRCLE_CENTRE_M, CIRCLE_RADIUS_M), dr, atol=1e-15)
    np.testing.assert_allclose(path_distance_m(path, pts), np.abs(dr), atol=1e-11)


def test_contour_error_ignores_the_lag_along_the_path():
    """A point on the path, wherever along it, has no contour error; one beside a segment end has its distance;
    a dwell (the same vertex many times) does not hide the segments next to it."""
    path = np.c_[np.r_[np.linspace(0.0, 1.0, 11), [1.0] * 50], np.zeros(61)]
    np.testing.assert_allclose(path_distance_m(path, np.array([[0.33, 0.0], [0.5, 2e-6], [1.5, 0.0],
                                                                  [0.97, 3e-6]])),
                               [0.0, 2e-6, 0.5, 3e-6], atol=1e-15)


def test_circle_trajectory_stays_on_the_circle():
    """Every point of the motion lies on the circle; feed 0 -> F -> 0, one full turn at F, inside the travel."""
    tr = get_trajectory("circle")
    t = np.arange(0.0, tr.duration_s, 1e-4)
    pos, vel, _ = tr.sample(t)
    assert pos[:, 0] == pytest.approx([0.0, 0.0], abs=1e-15)
    np.testing.assert_allclose(radial_error_m(pos.T, CIRCLE_CENTRE_M, CIRCLE_RADIUS_M), 0.0, atol=1e-12)
    speed = np.hypot(*vel)
    assert speed[0] == 0.0 and speed.max() == pytest.approx(CIRCLE_FEED_M_S, rel=1e-9)
    assert speed[-1] == pytest.approx(0.0, abs=1e-12)
    full_turn_s = 2 * math.pi * CIRCLE_RADIUS_M / CIRCLE_FEED_M_S
    s, v, _ = circle_arc(np.array([CIRCLE_RAMP_S, CIRCLE_RAMP_S + full_turn_s]))
    assert s[1] - s[0] == pytest.approx(2 * math.pi * CIRCLE_RADIUS_M) and v == pytest.approx([CIRCLE_FEED_M_S] * 2)
    check_within_travel(tr, [p.travel_m for p in FeedDrive(DEFAULT_MODEL).params])
