"""The physical valve's rating and spool lag (issue 14): the stated bandwidth, the rated flow,
the clipping count, and the servo's compensation of the lag."""

import math

import numpy as np
import pytest

from hdfrms_mj.params import load_preset
from hdfrms_mj.plant import hydraulics_physical
from hdfrms_mj.plant.actuators import ActuatorSet
from hdfrms_mj.plant.plant import Plant

pytestmark = pytest.mark.xdist_group("valve")  # module fixtures once

H = 1e-4


@pytest.fixture(scope="module")
def feasible():
    return load_preset("feasible")


def _spool(act, commands):
    """The spool (end of each step) and its mean over each step, (steps, n), under the
    commands (steps, n) through the plant's kernel, from rest at 0."""
    spool, valve, clipped = (np.zeros((1, act.n)) for _ in range(3))
    ends, means = [], []
    for row in commands:
        hydraulics_physical.spool_update(row[None, :], act, H, spool, valve, clipped)
        ends.append(spool[0].copy())
        means.append(valve[0].copy())
    return np.array(ends), np.array(means), clipped[0]


def test_a_current_step_through_the_plant_gives_the_stated_bandwidth(feasible):
    """A step of current on each valve of the arm (in the plant, between mj_steps): the spool
    reaches 1 - 1/e of the step after tau = 1 / (2 pi f_b) (f_b = 50 Hz in `feasible`), to
    5 % (the crossing interpolated between 0.1 ms samples of an exponential: 0.01 % error)."""
    plant = Plant(feasible, "physical", 5, 300.0)
    hold = plant.reset()[0]
    step = 0.5 * np.array([t.rated_current_a for t in (feasible.motor, feasible.cylinder2,
                                                       feasible.cylinder3)])
    spool = plant.views(0).spool
    rows = []
    for _ in range(200):  # 20 ms, 6 time constants
        plant.step(hold + step)
        rows.append(spool[0].copy())
    response = (np.array(rows) - hold) / step
    for j, table in enumerate((feasible.motor, feasible.cylinder2, feasible.cylinder3)):
        k = int(np.argmax(response[:, j] >= 1 - math.exp(-1)))
        lo, hi = response[k - 1, j], response[k, j]
        crossing = (k + (1 - math.exp(-1) - lo) / (hi - lo)) * H  # sample k at (k + 1) h
        assert crossing == pytest.approx(1 / (2 * math.pi * table.spool_bandwidth_hz),
                                         rel=0.05), j
        assert response[-1, j] == pytest.approx(1.0, abs=5e-3)


def test_the_spool_is_3db_down_at_its_bandwidth_and_stable_for_any(feasible):
    """A sine of current at f_b: the spool's amplitude is 1/sqrt(2) of the current's and it
    lags by 45 degrees, to 5 % (the first-order lag's -3 dB point); a bandwidth of 1 GHz
    follows the current within the step, 0.001 Hz barely moves, neither blows up."""
    act = ActuatorSet.from_preset(feasible)
    f_b = feasible.cylinder2.spool_bandwidth_hz
    t = np.arange(int(10 / f_b / H)) * H  # 10 periods
    amp = 0.5 * act.rated_current
    commands = amp * np.sin(2 * math.pi * f_b * t)[:, None]
    _, means, _ = _spool(act, commands)
    late = t >= 5 / f_b
    basis = np.exp(2j * math.pi * f_b * t[late])
    gain = (means[late] * basis.conj()[:, None]).mean(0) / (commands[late] * basis.conj()[:, None]
                                                            ).mean(0)
    assert np.abs(gain) == pytest.approx(np.full(3, 1 / math.sqrt(2)), rel=0.05)
    assert np.degrees(np.angle(gain)) == pytest.approx(np.full(3, -45.0), rel=0.05)
    for tau, check in ((1e-9 / (2 * math.pi), lambda ends: np.allclose(ends[-1], amp)),
                       (1e3 / (2 * math.pi), lambda ends: np.all(np.abs(ends) < 1e-3 * amp))):
        fast = act._replace(spool_tau=np.full(3, tau))
        ends, _, _ = _spool(fast, np.tile(amp, (50, 1)))
        assert np.all(np.isfinite(ends)) and check(ends)


def test_a_current_beyond_the_rating_gives_the_rated_flow_not_more(feasible):
    """Three times the rated current, either way: the spool settles at its stroke and the
    valve passes C_d w K_i I_rated sqrt(2 dp / rho) at the rated drop of 3.5 MPa across the
    feeding edge (written out from the preset; laminar region off, the pure square root, to
    1e-9), as hdfrms feasibility reports it; each clipped step is counted."""
    from hdfrms_mj.tools.feasibility import RATED_DROP_PA, feasibility

    act = ActuatorSet.from_preset(feasible)
    act = act._replace(fluid=act.fluid._replace(laminar=0.0))
    tables = (feasible.motor, feasible.cylinder2, feasible.cylinder3)
    rho, ps, pt = feasible.fluid.density_kg_m3, feasible.fluid.supply_pa, feasible.fluid.tank_pa
    rated_flow = np.array([t.discharge_coefficient * t.valve_width_m * t.valve_gain_m_a
                           * t.rated_current_a * math.sqrt(2 * RATED_DROP_PA / rho)
                           for t in tables])
    steps = 1000  # 31 time constants
    for sign in (1.0, -1.0):
        _, means, clipped = _spool(act, np.tile(3 * sign * act.rated_current, (steps, 1)))
        assert np.all(clipped == steps)
        assert np.all(np.abs(means) <= act.rated_current)
        for j in range(3):
            # the feeding edge: supply into chamber 1 (sign > 0) or chamber 1 to tank
            p1 = ps - RATED_DROP_PA if sign > 0 else pt + RATED_DROP_PA
            q1, _, _, _ = hydraulics_physical.port_flows(p1, 0.5 * (ps + pt), means[-1, j],
                                                         act, j)
            assert q1 == pytest.approx(sign * rated_flow[j], rel=1e-9)
    report = feasibility(feasible, 600.0)
    assert [j.rated_flow_m3_s for j in report.joints] == pytest.approx(rated_flow, rel=1e-12)
    assert all(j.rated_flow_margin > 1.2 and j.min_flow_margin > 2.0 for j in report.joints)


def test_the_plant_counts_the_steps_it_clips_and_the_paper_valve_is_ideal(feasible, paper):
    """50 steps at twice joint 2's rating and 50 within it: the plant's count says 50. The
    paper preset's valve (no rating, no lag) passes the command itself, bit for bit."""
    plant = Plant(feasible, "physical", 5, 0.0)
    hold = plant.reset()[0]
    over = hold + np.array([0.0, 2 * feasible.cylinder2.rated_current_a, 0.0])
    for n in range(100):
        plant.step(over if n < 50 else hold)
    assert plant.views(0).clipped[0].tolist() == [0.0, 50.0, 0.0]
    ideal = Plant(paper, "physical", 5, 0.0)
    hold = ideal.reset()[0]
    for _ in range(3):
        command = hold + np.array([5.0, -3.0, 7.0])
        ideal.step(command)
        v = ideal.views(0)
        assert np.array_equal(v.valve[0], command) and np.array_equal(v.spool[0], command)


def test_the_servo_lead_makes_the_spool_faster(feasible):
    """The physical servo's spool-lag compensation (controllers.servo_physical.spool_lead)
    composed with the plant's lag: a step of the servo's spool target reaches 1 - 1/e in
    under a third of the valve's own time constant, and settles on the target."""
    from controllers.servo import design_servo, servo_state
    from controllers.servo_physical import spool_lead
    from hdfrms_mj.design.actuator_model import actuator_model, designer_valves

    model, valve = actuator_model(feasible), designer_valves(feasible)
    servo = servo_state(design_servo(model), model, valve)
    act = ActuatorSet.from_preset(feasible)
    tau = valve.spool_tau[1]
    assert tau == act.spool_tau[1] > 0
    target = 0.2 * act.rated_current[1]
    commands = np.zeros((400, 3))
    for n in range(400):
        commands[n, 1] = spool_lead(servo, 1, 0.0 if n == 0 else target, tau, H, n == 0)
    ends, _, _ = _spool(act, commands)
    reached = int(np.argmax(ends[:, 1] >= (1 - math.exp(-1)) * target)) + 1
    assert reached * H < tau / 3
    assert ends[-1, 1] == pytest.approx(target, rel=1e-6)


def test_table4_runs_on_the_physical_plant_and_prints_its_valve_rows():
    """`hdfrms table4 --fidelity physical --preset feasible`: every case through the sweep
    engine in physical fidelity on `feasible`; the table says so and adds, per case, the peak
    current and the clipped and pressure-limited fractions (lines under 100 characters)."""
    from hdfrms_mj import api
    from hdfrms_mj.outputs.reports import table4_text
    from hdfrms_mj.runs.metrics import PAPER_TABLE4, TABLE4_CASES
    from hdfrms_mj.sweep.spec import table_runs

    specs = table_runs(TABLE4_CASES, fidelity="physical", preset="feasible")
    assert [s.values["scenario"] for s in specs] == list(TABLE4_CASES)
    assert all(s.scenario.fidelity == "physical" and s.scenario.preset == "feasible"
               for s in specs)
    fake = {k: [1e-3, 2e-3, 3e-3] for k in ("rmse", "ise", "iae", "rmse_steady",
                                             "ise_steady", "iae_steady", "settling_time_s")}
    fake |= {"peak_current_a": [0.29, 0.15, 0.024], "clipped_fraction": [0.0, 0.5, 0.0],
             "pressure_limited_fraction": [0.0, 0.0, 0.25]}
    table = api.Table4(TABLE4_CASES, {c: fake for c in TABLE4_CASES}, PAPER_TABLE4,
                       "physical", "feasible")
    saved = table.as_dict()
    assert saved["fidelity"] == "physical" and saved["preset"] == "feasible"
    text = table4_text(saved)
    assert text.splitlines()[1] == "every case in fidelity physical, preset feasible"
    assert "0.15 A" in text and "50.0%" in text and "25.0%" in text
    assert max(len(line) for line in text.splitlines()) < 100
