"""The critic learns online (controllers/critic_learning.py, issue 15).

Fast checks: the start options, the optimum of the learning design (w* reproduces e'Pe), the
compiled learning step on an exact double integrator (the model the critic's cost is written
for: policy iteration must reach w* there), and a short plant run's log. The slow checks run
the shipped adp-learning scenario (40 s each, the fused loop) for the bounds of the issue.
"""

from importlib import resources

import numpy as np
import pytest
from numba import njit

from controllers.adp import PAPER_W0, critic_value, design_critic, optimal_weights
from controllers.composite import CompositeConfig, CompositeController
from controllers.critic_learning import learning_step
from controllers.critic_start import critic_start
from hdfrms_mj import api
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import load_preset
from hdfrms_mj.runs.learning import learning_study, start_sweep
from hdfrms_mj.runs.learning_metrics import run_metrics
from hdfrms_mj.runs.scenarios import load_scenario

# the tests of the module fixture `study` share a worker (it runs once); xdist joins two
# group marks into a third group, so the Ray test below carries only its own
ONE_STUDY = pytest.mark.xdist_group("critic_learning")

UNITS = np.array([0, 0, 1, 1, 1, 1, 1, 1], bool)  # joint 1 (velocity source) does not learn


def _error(w, opt):
    return np.linalg.norm((w - opt)[UNITS]) / np.linalg.norm(opt[UNITS])


def test_critic_starts():
    opt = optimal_weights(design_critic())
    assert np.array_equal(opt[:6], PAPER_W0[:6]) and np.all(opt[6:] == 0.0)
    assert np.allclose(critic_start("scaled:0.2", opt), 0.2 * opt)
    assert np.array_equal(critic_start("paper", opt), PAPER_W0)
    assert np.all(critic_start("zero", opt) == 0.0)
    r = critic_start("random:3", opt)
    assert np.array_equal(r, critic_start("random:3", opt))  # seeded
    assert np.all(np.abs(r[:6] / opt[:6] - 1) <= 0.5)
    assert np.all(r[6:] == 0.0)  # within +-50 % of an optimum of 0
    for bad in ("best", "scaled:x", "random:-1", "scaled:nan", "optimal:2"):
        with pytest.raises(HdfrmsError):
            critic_start(bad, opt)


def test_optimum_reproduces_the_riccati_value():
    """w* of the learning design gives J = e'Pe near the origin (S(z) = z^2 + O(z^4)): at
    errors 1e-3 of the feature scales the relative difference is below 1e-5."""
    d = design_critic(cross_units=True)
    w = optimal_weights(d)
    rng = np.random.default_rng(0)
    for _ in range(5):
        e = rng.normal(size=6) * np.array([5e-4, 5e-4, 5e-4, 2e-3, 2e-3, 2e-3])
        value = critic_value(e, d.directions, d.eigenvalues, d.scales, w)
        assert value == pytest.approx(e @ d.P @ e, rel=1e-5)


def test_defaults_keep_todays_critic():
    ctl = CompositeController(load_preset("paper"), 0.0, 10)
    assert not ctl.state.learning.design.active
    assert np.array_equal(ctl.critic_weights, PAPER_W0)
    assert np.array_equal(ctl.critic.directions, design_critic().directions)


def _double_integrator(init, seconds, rate=1.0):
    """The compiled learning step on e'' = v + 0.3 sin 2t for joints 2 and 3 (s, rad/s^2)."""
    cfg = CompositeConfig(critic_start=init, critic_law="ls", learning_rate=rate,
                          probe_amplitude=5.0, probe_end_s=seconds)
    ctl = CompositeController(load_preset("paper"), 0.0, 10, cfg)
    st = ctl.state
    theta = np.array([0.0, 0.9, 0.5])  # |J| well away from 0
    e = np.array([0.0, 0.02, -0.02, 0.0, 0.0, 0.0])
    _integrate(st.learning, st.adp, st.slow, theta, e, int(seconds / 1e-4), 1e-4)
    return ctl.critic_weights.copy(), optimal_weights(ctl.critic)


@njit(cache=True)
def _integrate(learning, adp, slow, theta, e, steps, dt):
    """``steps`` semi-implicit Euler steps of the errors e (6,) under the learning's command."""
    v, zero = np.zeros(3), np.zeros(3)
    for n in range(steps):
        t = n * dt
        learning_step(learning, adp, slow, theta, e, zero, zero, t, dt, v)
        for j in range(3):
            e[3 + j] += dt * (v[j] + 0.3 * np.sin(2 * t))
            e[j] += dt * e[3 + j]


@pytest.mark.slow
def test_policy_iteration_reaches_the_optimum_on_the_model():
    """From 0.2 w* the batch law's windows (3 s) are Kleinman's iteration: 0.8 -> below 1e-3
    in 26 s; from w* the weights stay within 1e-3 (the features are quadratic to 1e-4 at
    these errors, the residue of the fit)."""
    w, opt = _double_integrator("scaled:0.2", 26.0)
    assert _error(w, opt) < 1e-3
    w, opt = _double_integrator("optimal", 12.0)
    assert _error(w, opt) < 1e-3


@pytest.mark.parametrize("kw,message", [({"gain_step": -1.0}, "gain_step = -1.0 must be"),
                                        ({"crossing_gain": 0.0}, "crossing_gain = 0.0 must be"),
                                        ({"crossing_gain": 1.5}, "crossing_gain = 1.5 must be")])
def test_learning_guards_are_checked(kw, message):
    from controllers.critic_start import learning_design

    d = design_critic(cross_units=True)
    with pytest.raises(HdfrmsError, match=message):
        learning_design(d.directions, optimal_weights(d), np.array([True, False, False]), **kw)


def test_gain_map_and_trust_region():
    """The gain map gives each joint's PD gains over w*'s (1 at w*, k at k w*); the trust
    region scales a window's step so that the gains change by at most gain_step of their
    size, and leaves a small step whole."""
    from controllers.critic_batch import gain_step_fraction
    from controllers.critic_start import learning_design, policy_gain_map

    d = design_critic(cross_units=True)
    opt = optimal_weights(d)
    g = policy_gain_map(d, opt)
    for k in (1.0, 0.2):
        for j in (1, 2):
            own = np.abs(d.directions[:, [j, 3 + j]]).sum(axis=1) > 0
            assert (k * opt[own, None] * g[own]).sum(axis=0) == pytest.approx([k, k])
    ld = learning_design(d.directions, opt, np.array([True, False, False]), gain_map=g)
    w = 0.2 * opt
    assert gain_step_fraction(ld, w, 0.21 * opt, 1) == 1.0
    a = gain_step_fraction(ld, w, 5.0 * opt, 1)  # gains 0.2 -> 5: 24x their size
    assert a == pytest.approx(1.0 / 24.0)
    ld0 = ld._replace(gain_step=0.0)
    assert gain_step_fraction(ld0, w, 5.0 * opt, 1) == 1.0


def test_short_plant_run_logs_the_learning():
    log = api.run("adp-learning", duration_s=6.0, critic_start="optimal").log
    t = log["t"]
    probe, res = log["probe_current"], log["critic_residual"]
    assert probe.shape == (t.size, 3) and res.shape == (t.size, 2)
    assert np.all(probe[t < 2.0] == 0.0)  # learning and probe start at 2 s
    assert np.all(probe[:, 0] == 0.0)  # joint 1 does not learn: no probe
    assert np.abs(probe[t > 2.5, 1]).max() > 1e-5  # the probe's current on joint 2 (A)
    assert np.all(np.isfinite(log["critic_weights"]))
    w = log["critic_weights"]
    assert np.max(np.linalg.norm(w[:, UNITS] - w[0, UNITS], axis=1)) \
        < 0.02 * np.linalg.norm(w[0, UNITS])


def test_scenario_critic_tables(tmp_path):
    s = load_scenario("adp-learning")
    assert s.control.critic_start == "scaled:0.2" and s.probe.amplitude == 5.0
    text = resources.files("hdfrms_mj.scenarios").joinpath("adp-learning.toml").read_text()
    path = tmp_path / "x.toml"
    path.write_text(text.replace("seed = 0", "sed = 0"))
    with pytest.raises(HdfrmsError, match=r"\[probe\] unknown option 'probe_sed' \(did you "
                                          r"mean 'probe_seed'\?\)"):
        load_scenario(str(path))


@pytest.fixture(scope="module")
def study():
    """The study's runs but the gradient law's (which docs/controller.md reports: on this
    scenario it is the frozen run to 2e-5)."""
    return learning_study("adp-learning", duration_s=40.0,
                          variants=("learning", "frozen", "optimal"))


@pytest.mark.slow
@ONE_STUDY
def test_adp_learning_converges(study):
    m = study["metrics"]
    learn, frozen, optimal = m["learning"], m["frozen"], m["optimal"]
    assert learn["weight_error_start"] == pytest.approx(0.8)
    assert learn["weight_error_end"] < 0.1
    assert learn["weight_error_drift_last_5s"] < 0.01
    assert learn["residual_to_cost_last_5s"] * 5 < frozen["residual_to_cost_last_5s"]
    assert optimal["max_weight_change_from_start"] < 0.02  # the optimum is a fixed point
    rms_l = np.array(learn["tracking_rms_last_5s_rad"])[1:]  # the joints that learn
    rms_f = np.array(frozen["tracking_rms_last_5s_rad"])[1:]
    rms_o = np.array(optimal["tracking_rms_last_5s_rad"])[1:]
    assert np.all(2 * rms_l < rms_f)
    assert np.all(rms_l < 1.2 * rms_o)


@pytest.mark.slow
@ONE_STUDY
def test_log_keeps_weights_and_probe(study):
    log = study["logs"]["learning"]
    t = log["t"]
    assert log["critic_weights"].shape == (t.size, 8)
    assert np.all(log["probe_current"][t >= 15.0] == 0.0)  # the probe ends at 15 s
    m = run_metrics(log, np.asarray(study["optimum"]), UNITS)
    assert m["weight_error_end"] == study["metrics"]["learning"]["weight_error_end"]


def test_a_start_it_cannot_recover_from_is_reported():
    """scaled:-1 (a destabilising policy) diverges within 1 s: reported with its time."""
    found = start_sweep("adp-learning", ["scaled:-1"], duration_s=2.0)
    message = found["scaled:-1"]["diverged"]
    assert float(message.split(" at t = ")[1].split(" s")[0]) < 1.0


@pytest.mark.slow
@pytest.mark.study  # 60-240 s: outside the default run (pytest --studies; or the shipped sweep)
@pytest.mark.xdist_group("ray")  # the Ray tests' process,
@pytest.mark.usefixtures("local_ray")  # and its Ray
def test_ten_random_starts_converge(tmp_path):
    """random:0..9 (each weight within +-50 % of w*) through the sweep engine (the shipped
    study critic-starts, 2 Ray workers; a study, run by `pytest --studies` or as `hdfrms sweep
    hdfrms_mj/sweeps/critic-starts.toml`), 25 s (the probe ends at 15 s): below 0.1 at the end,
    drifting less than 1 % over the last 5 s (all end at 1.8-2.2e-5, drifting 2.1e-5; at
    20 s random:3, 5 and 6 still drift 1.4-6.4 % over 15-20 s, their last windows' steps, as
    learning pauses within 0.04 m of J = 0; docs/controller.md has the 40 s numbers)."""
    from hdfrms_mj.cli import main
    from hdfrms_mj.sweep.store import load_rows

    text = resources.files("hdfrms_mj.sweeps").joinpath("critic-starts.toml").read_text()
    path = tmp_path / "starts.toml"
    path.write_text(text.replace("scenario_seed = true", "scenario_seed = true\nduration_s = 25.0"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2"]) == 0
    rows = load_rows(tmp_path / "out", 10)
    assert [r["values"]["critic_start"] for r in rows] == [f"random:{k}" for k in range(10)]
    for row in rows:
        start = row["values"]["critic_start"]
        assert row["status"] == "ok", (start, row["message"])
        m = row["metrics"]["critic_learning"]
        assert 0.1 < m["weight_error_start"] < 0.5, start
        assert m["weight_error_end"] < 0.1 and m["weight_error_drift_last_5s"] < 0.01, start
        assert m["converged"], start


def test_sweep_axis_critic_start():
    """critic_start as a sweep axis: checked before anything runs, the composite only."""
    from hdfrms_mj.sweep.spec import sweep_from_dict

    runs = sweep_from_dict({"sweep": {"scenario": "adp-learning"},
                            "axes": {"critic_start": ["random:4", "scaled:0.5"]}}).runs()
    assert [r.scenario.control.critic_start for r in runs] == ["random:4", "scaled:0.5"]
    for axes, match in (({"critic_start": ["best"]}, "critic_start 'best' must be"),
                        ({"controller": ["asmc"], "critic_start": ["zero"]}, "composite"),
                        ({"critic_init": ["zero"]}, "unknown option 'critic_init'")):
        with pytest.raises(HdfrmsError, match=match):
            sweep_from_dict({"sweep": {"scenario": "adp-learning"}, "axes": axes})


def test_feasible_preset_has_nothing_to_learn_in_paper_fidelity():
    """In paper fidelity with the feasible preset every joint runs as a velocity source
    (H12c): no critic unit learns. In physical fidelity the physical servo force-controls
    joints 2 and 3, whose units learn (tests/test_critic_learning_bounds.py)."""
    from hdfrms_mj.runs.closed_loop import make_controller
    from hdfrms_mj.runs.execute import run_config
    from hdfrms_mj.runs.learning_metrics import learning_units

    ctl = make_controller("composite", run_config(api.configure("adp-learning",
                                                                preset="feasible")))
    assert not learning_units(ctl.critic.directions, ctl.velocity_source).any()
    ctl = make_controller("composite", run_config(api.configure(
        "adp-learning", preset="feasible", fidelity="physical")))
    assert learning_units(ctl.critic.directions, ctl.velocity_source).tolist() == UNITS.tolist()
