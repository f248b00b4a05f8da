"""The critic learns online at 600 kg and in physical fidelity (issue 15).

600 kg: one module fixture runs adp-learning's study with a constant 600 kg payload once (40 s
each, the fused loop): learning from 0.2 w*, the same start frozen, and the optimal start
(learning and probe); two random starts (random:2 and random:4, which diverged at joint 2's
J = 0 crossings at 29.35 s and 16.79 s before the crossing gain) over 31 s. Physical
fidelity (feasible preset, the physical servo, joints 2 and 3 force-controlled): learning
against frozen, 30 s. Numbers: docs/controller.md, "The critic learning online".
"""

import numpy as np
import pytest

from hdfrms_mj import api
from hdfrms_mj.runs.learning import learning_study, start_sweep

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


def test_learning_beats_the_frozen_start_at_600kg(study):
    """The frozen 0.2 w* policy carries 600 kg through 40 s (its commands fall to half within
    |J| < 0.02 m, as every learning run's), but poorly: the learning run's residual ratio is
    >= 5x and its tracking >= 2x better over the last 5 s."""
    frozen, learn = study["metrics"]["frozen"], study["metrics"]["learning"]
    assert "diverged" not in frozen
    assert learn["residual_to_cost_last_5s"] * 5 < frozen["residual_to_cost_last_5s"]
    rms_l = np.array(learn["tracking_rms_last_5s_rad"])[1:]
    assert np.all(2 * rms_l < np.array(frozen["tracking_rms_last_5s_rad"])[1:])


def test_learning_tracks_within_20_percent_of_the_optimal_start(study):
    optimal = study["metrics"]["optimal"]
    assert "diverged" not in optimal
    rms_l = np.array(study["metrics"]["learning"]["tracking_rms_last_5s_rad"])[1:]
    assert np.all(rms_l < 1.2 * np.array(optimal["tracking_rms_last_5s_rad"])[1:])
    assert optimal["max_weight_change_from_start"] < 0.02  # the optimum is a fixed point


def test_random_starts_survive_the_crossings_at_600kg():
    """random:4 (diverged at 16.79 s) and random:2 (at 29.35 s) before the crossing gain: both
    pass joint 2's J = 0 crossings and converge by the bound."""
    found = start_sweep("adp-learning", ["random:2", "random:4"], payload_kg=600.0,
                        duration_s=31.0)
    for start, m in found.items():
        assert "diverged" not in m, (start, m.get("diverged"))
        assert m["converged"] and m["weight_error_end"] < 0.1, start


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
