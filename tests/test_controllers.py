"""Control laws: pure design steps and short closed loops on the MuJoCo plant (issue 5, part)."""

import math

import numpy as np
import pytest

from controllers.adp import critic_gradient, critic_value, design_critic, learn_linear_value
from controllers.composite import CompositeConfig, CompositeController
from controllers.lqr import lqr
from controllers.measurement import SinusoidReference
from hdfrms_mj.design.amm import AssumedModeModel
from hdfrms_mj.design.decomposition import hydraulic_coefficients
from hdfrms_mj.design.rigid import rigid_dynamics, rigid_parameters
from hdfrms_mj.plant.payload import PayloadSchedule
from hdfrms_mj.runs.closed_loop import ClosedLoop, RunConfig, make_controller
from hdfrms_mj.trajectory import paper_trajectory


@pytest.mark.parametrize("payload", [0.0, 600.0])
def test_rigid_model_is_the_amm_at_zero_deflection(paper, payload):
    amm = AssumedModeModel(paper, payload, "paper")
    p = rigid_parameters(paper, payload)
    rng = np.random.default_rng(3)
    M, h, g = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
    for _ in range(20):
        th, w = rng.uniform(-1.5, 1.5, 3), rng.uniform(-1.5, 1.5, 3)
        rigid_dynamics(th, w, p, M, h, g)
        x, xd = np.r_[th, 0, 0], np.r_[w, 0, 0]
        np.testing.assert_allclose(M, amm.mass_matrix(x)[:3, :3], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(h, amm.bias(x, xd)[:3], rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(g, amm.gravity(x)[:3], rtol=1e-12, atol=1e-9)


def test_modal_stiffness_and_eps_ordering_of_hazard_h12(paper):
    amm = AssumedModeModel(paper, 0.0, "paper")
    np.testing.assert_allclose(np.diag(amm.K), [7.1e9, 4.0e13], rtol=0.01)
    eps1 = hydraulic_coefficients(paper, [0, 0.5, 0.5]).eps1
    assert 1 / amm.K[0, 0] < eps1  # the paper's 0 < eps1 << eps2 fails (H12a)


def test_lqr_design_solves_riccati_on_a_textbook_case():
    # double integrator, Q = I, R = 1: P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3]
    d = lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1.0]])
    np.testing.assert_allclose(d.P, [[math.sqrt(3), 1], [1, math.sqrt(3)]], rtol=1e-10)
    np.testing.assert_allclose(d.K, [[1, math.sqrt(3)]], rtol=1e-10)
    assert d.riccati_residual < 1e-9 and np.all(d.poles.real < 0) and d.robustness_bound > 0
    # warm start (the gain schedule's): Newton-Kleinman from a nearby guess, the same P;
    # a guess whose gain does not stabilise falls back to the Schur method
    for guess in (1.3 * d.P, -d.P):
        w = lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1.0]], P0=guess)
        np.testing.assert_allclose(w.P, d.P, rtol=1e-10)
        assert w.riccati_residual < 1e-9


@pytest.mark.parametrize("payload", [0.0, 600.0])
def test_vibration_lqr_is_stabilising_along_the_trajectory(paper, payload):
    ctl = CompositeController(paper, payload, 10)
    theta, _, _ = paper_trajectory(np.linspace(0, 10, 41))
    designed, p0 = 0, None
    for th in theta:
        if min(abs(th[1]), abs(th[2])) < 0.05:
            continue  # both cylinders near J = 0: the fast subsystem loses its input (H3)
        design = ctl.design_vibration(th, warm_start=p0).lqr
        p0 = design.P  # the schedule's warm start from the last pose
        assert design.riccati_residual < 1e-9
        assert np.all(design.poles.real < 0)
        assert design.robustness_bound > 0
        designed += 1
    assert designed > 25


def test_adp_learning_law_converges_to_the_riccati_solution():
    A = np.array([[-1.0, 1.0], [-0.5, -0.5]])
    B = np.array([[0.0], [1.0]])
    Q, R = np.eye(2), np.array([[1.0]])
    exact = lqr(A, B, Q, R).P
    learned = learn_linear_value(A, B, Q, R, alpha=5.0, duration=1000.0, noise=1.0)
    assert np.abs(learned - exact).max() / np.abs(exact).max() < 0.02


def test_critic_has_no_bias_at_zero_error_and_matches_lqr_value_nearby():
    c = design_critic()
    grad = np.zeros((8, 6))
    critic_gradient(np.zeros(6), c.directions, c.eigenvalues, c.scales, grad)
    assert np.all(grad == 0.0)
    w = np.concatenate([c.w0[:6], [0.0, 0.0]])  # the paper's w0 gives the LQR value
    e = 1e-4 * np.array([1.0, -2.0, 0.5, 3.0, 1.0, -1.0])
    assert critic_value(e, c.directions, c.eigenvalues, c.scales, w) == pytest.approx(
        e @ c.P @ e, rel=1e-5)


def _closed_loop(paper, reference, theta0, duration, **options):
    cfg = RunConfig(paper, "paper", 10, PayloadSchedule.constant(0.0), duration_s=duration,
                    theta0=theta0, reference=reference)
    ctl = make_controller("composite", cfg, CompositeConfig(vibration=False, learn=False,
                                                            **options))
    return ClosedLoop(cfg, ctl).run()


def test_composite_holds_the_equilibrium(paper):
    theta0 = (1.0, 0.3, 0.3)
    log = _closed_loop(paper, SinusoidReference.hold(theta0), theta0, 0.5)
    assert np.abs(log["theta"] - np.array(theta0)).max() < 1e-4


def test_composite_tracks_a_shoulder_sinusoid_on_the_mujoco_plant(paper):
    theta0 = (1.0, 0.3, 0.2)
    ref = SinusoidReference(theta0, (0.0, 0.2, 0.0), (1.0, 1.5, 1.0), (0.0, 0.0, 0.0))
    log = _closed_loop(paper, ref, theta0, 3.0)
    # the start blend (0.3 s, critically damped) has merged into theta_d after ~2 s
    err = np.abs(log["theta"] - log["theta_ref"])[log["t"] > 2.0]
    assert err[:, 1].max() < 1e-3 and err[:, 2].max() < 1e-3
    assert np.abs(log["current_parts"][:, 2]).max() > 0  # the servo acts


@pytest.mark.parametrize("payload", [0.0, 300.0, 600.0])
def test_composite_tracks_the_paper_trajectory_on_the_mujoco_plant(paper, payload):
    """Paper preset and fidelity, no uncertainty, 10 s from the paper's initial state."""
    from hdfrms_mj.runs.metrics import run_metrics

    cfg = RunConfig(paper, "paper", 10, PayloadSchedule.constant(payload), duration_s=10.0)
    ctl = make_controller("composite", cfg)
    log = ClosedLoop(cfg, ctl).run()
    t, e = log["t"], log["theta"] - log["theta_ref"]
    steady = t >= 3.0
    away = steady & (np.abs(log["theta"][:, 1]) > 0.1) & (np.abs(log["theta"][:, 2]) > 0.1)
    rms = np.sqrt(np.mean(e[steady] ** 2, axis=0))
    rms_away = np.sqrt(np.mean(e[away] ** 2, axis=0))
    peak = np.abs(e[steady]).max(axis=0)  # includes every J = 0 crossing after 3 s
    m = run_metrics(log)
    print(f"{payload:g} kg: rms {rms}, away {rms_away}, peak {peak}, "
          f"peak P {np.array(m['peak_load_pressure_pa']) / 1e6} MPa, peak I {m['peak_current_a']}")
    assert np.all(rms < 0.01)
    assert np.all(rms_away < 2e-3)
    assert np.all(peak < 0.05)
    w = log["critic_weights"]
    assert np.all(np.isfinite(w)) and np.abs(w[-1] - w[-2000]).max() < 1e-3  # settled
    q = log["q"]
    assert np.abs(q[t > 8]).max() <= np.abs(q[(t > 1) & (t < 2)]).max()  # modes decay


def test_timescale_report_matches_the_closed_forms_of_hazard_h12(paper):
    from hdfrms_mj.design.timescales import timescale_report

    r = timescale_report(paper, samples=1001)
    light, heavy = r["payloads"]["0"], r["payloads"]["600"]
    # H12e: cylinder oil columns up to 4.4 Hz (A1) / 5.9 Hz (A2), at most 1.8 / 2.4 at 600 kg
    assert light["oil_column_hz"]["joint2_A1"][1] == pytest.approx(4.4, rel=0.05)
    assert light["oil_column_hz"]["joint2_A2"][1] == pytest.approx(5.9, rel=0.05)
    assert heavy["oil_column_hz"]["joint2_A1"][1] == pytest.approx(1.8, rel=0.05)
    assert heavy["oil_column_hz"]["joint2_A2"][1] == pytest.approx(2.4, rel=0.05)
    assert light["oil_column_hz"]["joint2_A1"][0] < 0.02  # J = 0 on the trajectory
    # motor: 190 Hz .. 10.5 kHz; the top differs by link 1's yaw inertia (docs/hazards.md H1:
    # 1.68 kg m^2 here against the paper's printed 0.19 kg m^2), corrected for here
    assert heavy["oil_column_hz"]["motor"][0] == pytest.approx(190.0, rel=0.05)
    top = light["oil_column_hz"]["motor"][1]
    i_top = 4 * 7e8 * 0.2**2 / 0.002 / (2 * math.pi * top) ** 2
    printed = 20 / 6 * (0.4**3 - 0.2**3)
    corrected = top * math.sqrt(i_top / (i_top - 1.68 + printed))
    assert corrected == pytest.approx(10.5e3, rel=0.05)
    assert light["bending_clamped_hz"][0] == pytest.approx(7.772, rel=1e-3)
    assert heavy["bending_clamped_hz"][0] == pytest.approx(2.315, rel=1e-3)
    assert max(light["leakage_damping_pole_per_s"][1:]) == pytest.approx(1.1e3, rel=0.05)
    assert any("fails (H12a)" in s for s in r["separations"])


@pytest.mark.slow
def test_uncertainty_keeps_the_bound_and_sat_chatters_less_than_sgn(paper):
    """Paper section 5.2 uncertainties at 600 kg; the servo's sat against sgn (Figure 11)."""
    from hdfrms_mj.runs.closed_loop import Uncertainty
    from hdfrms_mj.runs.metrics import high_frequency_current

    cfg = RunConfig(paper, "paper", 10, PayloadSchedule.constant(600.0), duration_s=10.0,
                    uncertainty=Uncertainty(), seed=1)
    logs = {}
    for switching in ("sat", "sgn"):
        ctl = make_controller("composite", cfg, CompositeConfig(switching=switching))
        logs[switching] = ClosedLoop(cfg, ctl).run()
    log = logs["sat"]
    e = (log["theta"] - log["theta_ref"])[log["t"] >= 3.0]
    assert np.all(np.sqrt(np.mean(e**2, axis=0)) < 0.01)
    assert np.abs(e).max() < 0.05
    hf_sat = np.array(high_frequency_current(logs["sat"]))
    hf_sgn = np.array(high_frequency_current(logs["sgn"]))
    print(f"high-frequency current (RMS of I minus its 20 ms mean): sat {hf_sat} A, "
          f"sgn {hf_sgn} A, ratio sgn / sat {hf_sgn / hf_sat}")
    assert np.all(hf_sat <= hf_sgn) and hf_sgn[1] > 2 * hf_sat[1]


@pytest.mark.parametrize("fidelity, preset, options", [
    ("paper", "paper", {}), ("physical", "feasible", {}),
    ("paper", "paper", {"schedule_every": 120}),  # a period the loop's hand-backs must meet
    ("physical", "feasible", {"switching": "sgn"}),  # sgn's chatter: the valves clip
])
def test_fused_fast_path_gives_the_same_log_as_the_general_path(fidelity, preset, options):
    """A payload step with the uncertainty on: every log key bitwise the same (in physical
    fidelity the chamber pressures, relief flags and the physical servo's currents too)."""
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.runs.closed_loop import Uncertainty

    logs = []
    for fast in (True, False):
        cfg = RunConfig(load_preset(preset), fidelity, 10,
                        PayloadSchedule.step(600.0, 200.0, 0.1), duration_s=0.3,
                        uncertainty=Uncertainty(), seed=3, fused=fast)
        ctl = make_controller("composite", cfg, CompositeConfig.for_fidelity(fidelity, **options))
        loop = ClosedLoop(cfg, ctl)
        logs.append(loop.run())
        assert loop.path == ("fused" if fast else "general")
        assert ctl.config.servo == ("physical" if fidelity == "physical" else "paper")
    keys = set(logs[1]) - {"wall_time_s"}
    assert set(logs[0]) - {"wall_time_s"} == keys
    assert fidelity == "paper" or {"chamber_pressure", "pressure_limited"} <= keys
    for key in sorted(keys):
        np.testing.assert_array_equal(logs[0][key], logs[1][key], err_msg=key)
    assert np.ptp(logs[0]["payload"]) == 400.0  # the step happened inside the run
    if options.get("switching") == "sgn":  # the clipped fractions across the hand-backs
        assert logs[0]["valve_clipped"][1:].max() > 0.0


@pytest.mark.parametrize("fused", [True, False])
def test_a_log_series_the_log_writer_does_not_write_fails_the_run_on_either_path(
        monkeypatch, fused):
    """One log writer serves both loops (hdfrms_mj.runs.log_writer): a series added to the
    schema that it does not write must fail the run loudly, on either path, not come back as
    a column of zeros."""
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.runs import log_writer

    cfg = RunConfig(load_preset("feasible"), "physical", 10, PayloadSchedule.constant(0.0),
                    duration_s=0.002, fused=fused)
    loop = ClosedLoop(cfg, make_controller("composite", cfg))
    loop.run()
    assert loop.path == ("fused" if fused else "general")
    written = tuple(k for k in log_writer.LOG_KEYS if k != "pressure_limited")
    monkeypatch.setattr(log_writer, "LOG_KEYS", written)
    with pytest.raises(RuntimeError, match=r"does not write \['pressure_limited'\]"):
        ClosedLoop(cfg, make_controller("composite", cfg)).run()


def _measurements(n, segments=10, seed=4):
    from controllers.measurement import Measurement

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(Measurement(np.array([1.0, 0.1, 0.2]) + 0.02 * rng.standard_normal(3),
                               0.5 * rng.standard_normal(3), 1e5 * rng.standard_normal(3),
                               1e-3 * rng.standard_normal(segments),
                               1e-2 * rng.standard_normal(segments)))
    return out


@pytest.mark.slow
def test_compiled_step_from_python_and_from_a_compiled_loop_equals_the_general_path(paper):
    """ctl.compiled() -> (step, state): the same bits whether the controller's __call__,
    Python or a compiled loop (the first-class function a fused loop receives) runs it."""
    from numba import njit

    @njit
    def loop(step, state, t, thetas, rates, forces, hinges, hinge_rates, pressures, currents):
        for n in range(t.shape[0]):
            step(t[n], n == 0, thetas[n], rates[n], forces[n], hinges[n], hinge_rates[n],
                 pressures[n], state)
            currents[n] = state.current

    ms = _measurements(300)
    theta0 = (1.0, 0.1, 0.2)
    general = CompositeController(paper, 300.0, 10)
    general.reset(theta0)
    want = np.array([general(n * 1e-4, m).copy() for n, m in enumerate(ms)])
    stack = [np.array([getattr(m, k) for m in ms]) for k in
             ("theta", "theta_dot", "actuator_force", "hinge_angles", "hinge_rates",
              "chamber_pressures")]
    for mode in ("python", "compiled"):
        ctl = CompositeController(paper, 300.0, 10)
        ctl.reset(theta0)
        assert ctl.schedule_every == 500  # no reschedule within these 300 steps
        ctl.schedule(ms[0].theta, 0.0)
        ctl.start(ms[0].theta_dot)
        step, state = ctl.compiled()
        t = np.arange(len(ms)) * 1e-4
        got = np.zeros((len(ms), 3))
        if mode == "python":
            for n, m in enumerate(ms):
                step(t[n], n == 0, m.theta, m.theta_dot, m.actuator_force, m.hinge_angles,
                     m.hinge_rates, m.chamber_pressures, state)
                got[n] = ctl.current
        else:
            loop(step, state, t, *stack, got)
        ctl.advance(len(ms))
        np.testing.assert_array_equal(got, want, err_msg=mode)
        np.testing.assert_array_equal(ctl.critic_weights, general.critic_weights)
        assert ctl.steps == general.steps == len(ms)


def test_a_failed_first_design_raises_and_a_failed_reschedule_is_recorded(paper):
    """With the paper's collinear mounts both cylinders have J = 0 at theta2 = theta3 = 0: the
    SFS has no input from them (B_k's columns vanish, H3) and the LQR has no solution."""
    from hdfrms_mj.errors import HdfrmsError

    ctl = CompositeController(paper, 600.0, 10)
    with pytest.raises(HdfrmsError, match="initial pose"):
        ctl.reset((0.5, 0.0, 0.0))
    ctl.reset((1.0, 0.1, 0.2))
    gains = ctl.gains.copy()
    assert np.abs(gains).max() > 0 and ctl.failed_designs == []
    assert not ctl.schedule(np.array([0.5, 0.0, 0.0]), 1.25)
    np.testing.assert_array_equal(ctl.gains, gains)  # the last gains are kept
    (failure,) = ctl.failed_designs
    assert failure.time_s == 1.25 and failure.theta == (0.5, 0.0, 0.0)
    assert "LinAlgError" in failure.reason
    assert ctl.schedule(np.array([1.0, 0.3, 0.4]))  # the next pose designs again
    assert np.abs(ctl.gains - gains).max() > 0 and len(ctl.failed_designs) == 1
    ctl.reset((1.0, 0.1, 0.2))
    assert ctl.failed_designs == []  # per run


def test_paper_trajectory_is_the_controllers_reference():
    t = np.linspace(0.0, 10.0, 101)
    for a, b in zip(paper_trajectory(t), SinusoidReference.paper().at(t), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
