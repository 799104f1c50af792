"""Reference trajectories: the reconstructed ones and CSV loading with its errors."""

from __future__ import annotations

import numpy as np
import pytest

from twin.errors import TrajectoryError
from twin.reference.trajectory import CSV_MAX_SPACING_S, NAMED, check_within_travel, get_trajectory, load_csv


@pytest.mark.parametrize(("name", "peak"), [("nominal", 0.1), ("high-speed", 0.2)])
def test_named_trajectory_shape(name, peak):
    """Both axes move, reach the peak speed, reverse at speed, start and end at rest at 0."""
    tr = get_trajectory(name)
    t = np.arange(0.0, tr.duration_s, 1e-4)
    pos, vel, acc = tr.sample(t)
    for i in range(2):
        assert np.abs(vel[i]).max() == pytest.approx(peak, rel=1e-6)
        assert pos[i][0] == 0.0 and abs(pos[i][-1]) < 1e-9
        # reversals: the velocity changes sign, and at speed (the acceleration there is large)
        moving = np.flatnonzero(np.abs(vel[i]) > 1e-9)
        reversals = moving[:-1][vel[i][moving[:-1]] * vel[i][moving[1:]] < 0.0]
        assert len(reversals) == (1 if i == 0 else 2)
        assert np.all(np.abs(acc[i][reversals]) > 0.3 * (peak / 0.1) ** 2)


@pytest.mark.parametrize("name", list(NAMED))
def test_named_trajectory_is_smooth(name):
    """Position, velocity and acceleration are continuous (no jump between 0.1 ms samples)."""
    tr = get_trajectory(name)
    t = np.arange(0.0, tr.duration_s + 0.5, 1e-4)
    pos, vel, acc = tr.sample(t)
    assert np.abs(np.diff(acc, axis=1)).max() < 0.01          # m/s^2 per 0.1 ms: no acceleration step
    np.testing.assert_allclose(np.gradient(pos, t, axis=1), vel, atol=2e-5)
    np.testing.assert_allclose(np.gradient(vel, t, axis=1), acc, atol=2e-3)


def test_high_speed_is_the_nominal_path_twice_as_fast():
    nominal, fast = get_trajectory("nominal"), get_trajectory("high-speed")
    assert fast.duration_s == pytest.approx(nominal.duration_s / 2)
    t = np.linspace(0, fast.duration_s, 777)
    p_fast, v_fast, a_fast = fast.sample(t)
    p_nom, v_nom, a_nom = nominal.sample(2 * t)
    np.testing.assert_allclose(p_fast, p_nom, atol=1e-12)
    np.testing.assert_allclose(v_fast, 2 * v_nom, atol=1e-12)
    np.testing.assert_allclose(a_fast, 4 * a_nom, atol=1e-9)


def test_reference_holds_the_last_point_after_the_end():
    tr = get_trajectory("nominal")
    pos, vel, acc = tr.sample(np.array([tr.duration_s, tr.duration_s + 1.0, tr.duration_s + 100.0]))
    np.testing.assert_array_equal(pos[:, 1], pos[:, 0])
    np.testing.assert_array_equal(pos[:, 2], pos[:, 0])
    assert np.all(vel[:, 1:] == 0.0) and np.all(acc[:, 1:] == 0.0)


def _write(tmp_path, text, name="traj.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _sampled_csv(tmp_path, columns=("t", "x1", "x2"), dt=1e-3, t_end=1.0):
    t = np.arange(0.0, t_end + dt / 2, dt)
    values = {"t": t, "x1": 0.01 * np.sin(3 * t), "x2": 0.02 * (1 - np.cos(2 * t)),
              "v1": 0.03 * np.cos(3 * t), "v2": 0.04 * np.sin(2 * t),
              "a1": -0.09 * np.sin(3 * t), "a2": 0.08 * np.cos(2 * t)}
    lines = [",".join(columns)] + [",".join(f"{values[c][k]:.17g}" for c in columns) for k in range(len(t))]
    return _write(tmp_path, "\n".join(lines) + "\n"), values


def test_csv_derivatives_come_from_a_smooth_fit(tmp_path):
    """With only positions, velocity and acceleration are the spline derivatives (exact for smooth data)."""
    path, _ = _sampled_csv(tmp_path)
    tr = load_csv(path)
    t = np.linspace(0.01, 0.99, 500)
    pos, vel, acc = tr.sample(t)
    np.testing.assert_allclose(pos[0], 0.01 * np.sin(3 * t), atol=1e-12)
    np.testing.assert_allclose(vel[0], 0.03 * np.cos(3 * t), atol=1e-9)
    np.testing.assert_allclose(acc[1], 0.08 * np.cos(2 * t), atol=1e-6)
    assert tr.duration_s == pytest.approx(1.0)


def test_csv_given_derivatives_are_used(tmp_path):
    path, _ = _sampled_csv(tmp_path, columns=("t", "x1", "x2", "v1", "v2", "a1", "a2"))
    tr = load_csv(path)
    _, vel, acc = tr.sample(np.array([0.5]))
    assert vel[0, 0] == pytest.approx(0.03 * np.cos(1.5), abs=1e-12)
    assert acc[1, 0] == pytest.approx(0.08 * np.cos(1.0), abs=1e-12)


@pytest.mark.parametrize(("text", "message"), [
    ("", "empty trajectory file"),
    ("t,x1\n0,0\n", "missing column 'x2'"),
    ("t,x1,x2,speed\n0,0,0,1\n", "unknown column 'speed'"),
    ("t,x1,x2\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(3)), "at least 6"),
    ("t,x1,x2\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(6)) + "0.006,nan,0\n", "NaN and Inf"),
    ("t,x1,x2\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(6)) + "0.006,inf,0\n", "NaN and Inf"),
    ("t,x1,x2\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(6)) + "0.004,0,0\n", "not strictly increasing at line 8"),
    ("t,x1,x2\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(6)) + "0.005,0,0\n", "not strictly increasing"),
    ("t,x1,x2\n" + "".join(f"{k * 0.05},0,0\n" for k in range(8)), "too coarse"),
    ("t,x1,x2\n" + "".join(f"{0.1 + k * 1e-3},0,0\n" for k in range(8)), "must start at 0"),
    ("t,x1,x2\n0,0,0\n0.001,zero,0\n", "not a number"),
    ("t,x1,x2\n0,0\n", "has 2 values"),
])
def test_csv_errors_name_the_problem(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(TrajectoryError, match=message) as info:
        load_csv(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_csv_spacing_limit_is_inclusive(tmp_path):
    path, _ = _sampled_csv(tmp_path, dt=CSV_MAX_SPACING_S, t_end=0.2)
    assert load_csv(path).duration_s == pytest.approx(0.2)


def test_unknown_and_missing_trajectories():
    with pytest.raises(TrajectoryError, match="unknown trajectory 'spiral'"):
        get_trajectory("spiral")
    with pytest.raises(TrajectoryError, match=r"not found|cannot read"):
        get_trajectory("/no/such/file.csv")


def test_travel_check(tmp_path):
    tr = get_trajectory("nominal")
    check_within_travel(tr, [(-0.2, 0.2), (-0.15, 0.15)])
    with pytest.raises(TrajectoryError, match=r"axis x1 goes to .* beyond its travel"):
        check_within_travel(tr, [(-0.2, 0.05), (-0.15, 0.15)])


def _circle_csv(tmp_path, rounding_m):
    """A 40 mm circle at 100 mm/s sampled every 1 ms, rounded to ``rounding_m`` as a CAM export would."""
    r, w = 0.04, 0.1 / 0.04
    t = np.arange(0.0, 2 * np.pi / w, 1e-3)
    x1, x2 = r * np.sin(w * t), r * (1 - np.cos(w * t))
    lines = ["t,x1,x2"] + [f"{a:.6f},{round(b / rounding_m) * rounding_m:.9f},{round(c / rounding_m) * rounding_m:.9f}"
                           for a, b, c in zip(t, x1, x2)]
    return _write(tmp_path, "\n".join(lines), "circle.csv"), r * w * w


def test_csv_rounding_does_not_turn_into_acceleration_spikes(tmp_path):
    """A path rounded to 1 um keeps its true acceleration (r*w^2) within 5 %: the fit smooths."""
    path, peak = _circle_csv(tmp_path, 1e-6)
    tr = load_csv(path)
    _, _, acc = tr.sample(np.linspace(0.05, tr.duration_s - 0.05, 3000))
    assert np.abs(acc).max() == pytest.approx(peak, rel=0.05)


def test_csv_with_a_byte_order_mark(tmp_path):
    path, _ = _sampled_csv(tmp_path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert load_csv(path).duration_s == pytest.approx(1.0)


def test_infeasible_reference_is_refused(tmp_path):
    """A 10 mm step asks for far more force than the drive has: refused with the force it needs."""
    from twin.plant.feed_drive import FeedDrive
    from twin.reference.trajectory import check_feasible
    rows = ["t,x1,x2"] + [f"{k * 1e-3:.3f},{0.01 if k >= 100 else 0.0},0" for k in range(200)]
    path = _write(tmp_path, "\n".join(rows))
    with pytest.raises(TrajectoryError, match=r"axis x1 needs \d+ N at t = .* beyond the 1248 N its drive delivers"):
        check_feasible(load_csv(path), FeedDrive().params, (30.0, 30.0))
    check_feasible(get_trajectory("high-speed"), FeedDrive().params, (30.0, 30.0))


def test_the_sparse_least_squares_fit_is_scipys_lsq_spline():
    # smooth_fit solves the normal equations itself (linear in the samples, where make_lsq_spline's QR
    # is quadratic: 3 minutes for a million rows); the spline must be the same one.
    from scipy.interpolate import make_lsq_spline

    from twin.reference.trajectory import smooth_fit

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(1e-4, 1e-3, 3000))
    t -= t[0]
    y = 1e-3 * np.sin(7 * t) + 1e-7 * rng.standard_normal(t.size)
    fit = smooth_fit(t, y)
    reference = make_lsq_spline(t, y, fit.t, k=5)
    np.testing.assert_allclose(fit.c, reference.c, rtol=0, atol=1e-15)
