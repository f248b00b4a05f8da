"""The critic learns online at 600 kg and in physical fidelity (issue 15).

600 kg: one module fixture runs adp-learning's study with a constant 600 kg payload once (40 s
each where they last, the fused loop): learning from 0.2 w*, the same start frozen, and the
optimal start (learning and probe). The frozen poor start cannot carry 600 kg: it diverges at
12.45 s (joint 3 errs by 0.19 rad RMS before), so the comparisons against it take its last 5 s
before the divergence. Physical fidelity (feasible preset, the physical servo, joints 2 and 3
force-controlled): learning against frozen, 30 s. Numbers: docs/controller.md, "The critic
learning online".
"""

import numpy as np
import pytest

from hdfrms_mj import api
from hdfrms_mj.runs.learning import learning_study, run_metrics

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("critic_learning_bounds")]
UNITS = np.array([0, 0, 1, 1, 1, 1, 1, 1], bool)  # joint 1 (velocity source) does not learn


@pytest.fixture(scope="module")
def study():
    return learning_study("adp-learning", payload_kg=600.0, duration_s=40.0,
                          variants=("learning", "frozen", "optimal"))


def test_learning_converges_at_600kg(study):
    learn = study["metrics"]["learning"]
    assert "diverged" not in learn
    assert learn["weight_error_start"] == pytest.approx(0.8)
    assert learn["weight_error_end"] < 0.1
    assert learn["weight_error_drift_last_5s"] < 0.01
    assert np.all(np.isfinite(study["logs"]["learning"]["critic_weights"]))


def test_frozen_poor_start_cannot_carry_600kg(study):
    """The frozen 0.2 w* policy diverges (a reported divergence, with its time); over its last
    5 s before that, its residual ratio is >= 5x and its tracking >= 2x worse than the
    learning run's last 5 s."""
    message = study["metrics"]["frozen"]["diverged"]
    assert 12.0 < float(message.split(" at t = ")[1].split(" s")[0]) < 13.5
    frozen = run_metrics(study["logs"]["frozen"], np.asarray(study["optimum"]), UNITS)
    learn = study["metrics"]["learning"]
    assert learn["residual_to_cost_last_5s"] * 5 < frozen["residual_to_cost_last_5s"]
    rms_l = np.array(learn["tracking_rms_last_5s_rad"])[1:]
    assert np.all(2 * rms_l < np.array(frozen["tracking_rms_last_5s_rad"])[1:])


def test_learning_tracks_within_20_percent_of_the_optimal_start(study):
    optimal = study["metrics"]["optimal"]
    assert "diverged" not in optimal
    rms_l = np.array(study["metrics"]["learning"]["tracking_rms_last_5s_rad"])[1:]
    assert np.all(rms_l < 1.2 * np.array(optimal["tracking_rms_last_5s_rad"])[1:])
    # at 600 kg the optimum is a fixed point to 6 % only (windows between joint 2's J = 0
    # crossings fit with a bias: 5.1 % at most over 40 s), not to the 2 % of 0 kg
    assert optimal["max_weight_change_from_start"] < 0.06


@pytest.fixture(scope="module")
def physical():
    s = api.configure("adp-learning", fidelity="physical", preset="feasible")
    return learning_study(s, duration_s=30.0, variants=("learning", "frozen"))


def test_physical_fidelity_learns(physical):
    """adp-learning --fidelity physical --preset feasible: the same bounds (the optimal start
    is in docs/controller.md: it tracks as the learning run to 1e-4)."""
    assert physical["units"] == UNITS.tolist()  # joints 2 and 3 learn (force-controlled)
    learn, frozen = physical["metrics"]["learning"], physical["metrics"]["frozen"]
    assert learn["weight_error_start"] == pytest.approx(0.8)
    assert learn["weight_error_end"] < 0.1 and learn["weight_error_drift_last_5s"] < 0.01
    assert learn["residual_to_cost_last_5s"] * 5 < frozen["residual_to_cost_last_5s"]
    rms_l = np.array(learn["tracking_rms_last_5s_rad"])[1:]
    assert np.all(2 * rms_l < np.array(frozen["tracking_rms_last_5s_rad"])[1:])
