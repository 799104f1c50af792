"""The paper's controllers in closed loop with the twin, in the Table 4 conditions (paper-sim)."""

from __future__ import annotations

import numpy as np
import pytest

from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run


def _run(**config):
    mem = MemorySink()
    result = run(prepare(RunConfig(**config)), [mem])
    report = result.to_json()
    assert result.status == "ok", result.message
    return report, mem


@pytest.fixture(scope="module")
def paper_sim():
    return {name: _run(controller=name) for name in ("asmc", "asmcig", "smcu", "asmcu", "cascade")}


def _metric(paper_sim, controller, axis, key):
    return paper_sim[controller][0]["axes"][axis][key]


@pytest.mark.parametrize("axis", ["x1", "x2"])
def test_asmcu_beats_asmc_as_table_4_claims(paper_sim, axis):
    """Mean |e| at most half of ASMC's (paper: 0.14x) and max |e| below ASMC's (paper: ~0.7x)."""
    assert _metric(paper_sim, "asmcu", axis, "mean_abs_error_m") <= 0.5 * _metric(paper_sim, "asmc", axis,
                                                                                   "mean_abs_error_m")
    assert _metric(paper_sim, "asmcu", axis, "max_abs_error_m") < _metric(paper_sim, "asmc", axis, "max_abs_error_m")


@pytest.mark.parametrize("axis", ["x1", "x2"])
def test_compensator_carries_the_disturbance(paper_sim, axis):
    """With the compensator connected, Je*v takes over d = 30 N during the motion; SMCU, which has
    it too, tracks as well; without it (ASMC), the error sits near the ASMC steady state d/(Je*k*A)."""
    _, mem = paper_sim["asmcu"]
    moving = (mem["time_s"] > 1.0) & (mem["time_s"] < 2.2)
    je = {"x1": 88.08, "x2": 97.9}[axis]
    assert np.median(je * mem[f"{axis}/ctrl/v_m_s2"][moving]) == pytest.approx(30.0, rel=0.25)
    assert _metric(paper_sim, "smcu", axis, "mean_abs_error_m") <= 0.5 * _metric(paper_sim, "asmc", axis,
                                                                                  "mean_abs_error_m")
    _, asmc = paper_sim["asmc"]
    k_hat = asmc[f"{axis}/ctrl/k_hat_1_s"][moving]
    a = 510.0 + 1.5 * asmc[f"{axis}/ctrl/psi"][moving]
    predicted = np.median(30.0 / je / (k_hat * a))
    assert np.median(np.abs(asmc[f"{axis}/error_m"][moving])) == pytest.approx(predicted, rel=0.15)


@pytest.mark.parametrize("axis", ["x1", "x2"])
def test_adaptation_settles_where_eq13_puts_it(paper_sim, axis):
    """ASMC's k_hat leaves Table 2's 1000 and settles where |s_bar| = eps, i.e. k = (d/Je)/eps;
    a disconnected adaptation would stay at 1000. ASMCU's compensator keeps |s_bar| inside the
    band, so its k_hat decreases."""
    je = {"x1": 88.08, "x2": 97.9}[axis]
    _, asmc = paper_sim["asmc"]
    moving = (asmc["time_s"] > 1.0) & (asmc["time_s"] < 2.2)
    assert np.median(asmc[f"{axis}/ctrl/k_hat_1_s"][moving]) == pytest.approx(30.0 / je / 3.8147e-4, rel=0.05)
    _, asmcu = paper_sim["asmcu"]
    k = asmcu[f"{axis}/ctrl/k_hat_1_s"]
    assert k[0] == 1000.0 and k[-1] < 950.0
    assert np.all(k >= 100.0)
    assert np.all(np.diff(asmcu[f"{axis}/ctrl/mu_m_s2"]) >= 0.0)


def test_asmcig_raises_lambda_and_lowers_the_error(paper_sim):
    for axis in ("x1", "x2"):
        assert _metric(paper_sim, "asmcig", axis, "mean_abs_error_m") < _metric(paper_sim, "asmc", axis,
                                                                                 "mean_abs_error_m")


def test_literal_reading_compensates_friction_twice():
    """The literal reference-model input makes the compensator re-inject L*sign(xd): ASMCU loses its edge."""
    nominal, _ = _run(controller="asmcu", duration_s=1.5)
    literal, _ = _run(controller="asmcu", duration_s=1.5, reference_input="literal")
    for axis in ("x1", "x2"):
        assert literal["axes"][axis]["mean_abs_error_m"] > 3 * nominal["axes"][axis]["mean_abs_error_m"]
    assert literal["readings"]["reference_input"] == "literal"


def test_internal_signals_are_recorded(paper_sim):
    _, mem = paper_sim["asmcu"]
    for axis in ("x1", "x2"):
        for name in ("s_bar_m_s", "psi", "k_hat_1_s", "xbar_m", "xbar_dot_m_s", "z_m", "z_dot_m_s", "s_m_s",
                     "mu_m_s2", "v_m_s2"):
            assert np.all(np.isfinite(mem[f"{axis}/ctrl/{name}"]))
    _, mem = paper_sim["asmc"]
    assert "x1/ctrl/z_m" not in mem.columns and "x1/ctrl/k_hat_1_s" in mem.columns


@pytest.mark.parametrize("axis", ["x1", "x2"])
def test_mu_adaptation_pulls_the_uncertainty_state_back(paper_sim, axis):
    """Eq. (21) grows mu, whose switching term brings z back from its excursion; without it
    (mu frozen at 0) z would keep drifting at -q/alpha. Fails if eq. (21) is disconnected."""
    _, mem = paper_sim["asmcu"]
    z, mu = mem[f"{axis}/ctrl/z_m"], mem[f"{axis}/ctrl/mu_m_s2"]
    assert mu[-1] > 0.3
    assert abs(z[-1]) < 0.4 * np.abs(z).max()


def test_own_error_reading_keeps_z_small_but_loses_the_benefit():
    """With eq. (12) on the model's own error the model tracks the reference by itself: z stays
    at the um level, and the compensator no longer removes ASMC's error."""
    report, mem = _run(controller="asmcu", reference_input="own-error", duration_s=1.5)
    asmc, _ = _run(controller="asmc", duration_s=1.5)
    for axis in ("x1", "x2"):
        assert np.abs(mem[f"{axis}/ctrl/z_m"]).max() < 5e-6
        assert report["axes"][axis]["mean_abs_error_m"] > 0.8 * asmc["axes"][axis]["mean_abs_error_m"]
