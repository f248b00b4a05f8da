"""The physical servo's load-pressure compensation against the plant's valve (issue 14)."""

import numpy as np
import pytest

from controllers.servo_physical import inverse_flow
from hdfrms_mj.design.actuator_model import actuator_model, designer_valves, valve_model
from hdfrms_mj.params import load_preset
from hdfrms_mj.plant import hydraulics_physical
from hdfrms_mj.plant.actuators import ActuatorSet
from hdfrms_mj.plant.geometry import length_and_arm

pytestmark = pytest.mark.xdist_group("servo_physical")  # module fixtures once


@pytest.fixture(scope="module")
def feasible():
    return load_preset("feasible")


@pytest.mark.parametrize("joint", [0, 1, 2])  # the motor (A2 / A1 = 1), both cylinders (0.75)
@pytest.mark.parametrize("sign", [1.0, -1.0])  # both spool directions
@pytest.mark.parametrize("p1, p2", [(4e6, 18e6), (15e6, 2e6), (12e6, 12e6), (0.5e6, 24.5e6)])
def test_inverse_flow_composed_with_plant_orifice_is_identity(feasible, joint, sign, p1, p2):
    """u = w1 Q1 - w2 Q2 of the plant's port flows at the inverted current equals the asked u
    to 1e-9 (the inverse divides by the plant's own orifice law, read with the designer's
    numbers: here the designer's preset is the plant's)."""
    act, model, valve = ActuatorSet.from_preset(feasible), actuator_model(feasible), \
        designer_valves(feasible)
    y = 0.5 * (act.y_min[joint] + act.y_max[joint]) if joint else 0.3
    v1, v2 = hydraulics_physical.volumes(y, valve, joint)
    w1, w2 = model.area1[joint] / v1, model.area2[joint] / v2
    for u in sign * np.array([1e-6, 1e-3, 1.0, 30.0]):  # 1/s: small to a full-stroke speed
        current = inverse_flow(u, p1, p2, w1, w2, valve, joint)
        assert np.sign(current) == sign
        q1, _, q2, _ = hydraulics_physical.port_flows(p1, p2, current, act, joint)
        assert w1 * q1 - w2 * q2 == pytest.approx(u, rel=1e-9)


def test_physical_servo_pushes_towards_its_target_and_keeps_the_sum(feasible):
    """At rest (no rod speed, hence no friction; p1 = p2 leaves no leakage to make up), the
    valve flow is the force loop's alone: the spool moves the way F_s - F says on each
    cylinder, and the logged parts add up to the current, I = I_s2 + I_f2 + I_f1."""
    from controllers.composite import CompositeConfig, CompositeController
    from controllers.measurement import Measurement

    ctl = CompositeController(feasible, 300.0, 10, CompositeConfig(
        servo="physical", vibration=False, learn=False, start_blend_s=0.0))
    model, valve = actuator_model(feasible), designer_valves(feasible)
    assert hydraulics_physical.friction(0.0, valve, 1)[0] == 0.0
    ctl.reset()
    p = np.full((3, 2), 10e6)
    force = model.area1 * p[:, 0] - model.area2 * p[:, 1]
    m = Measurement(np.array([0.3, 0.4, 0.2]), np.zeros(3), force, np.zeros(10), np.zeros(10),
                    p)
    ctl(0.0, m)
    error = ctl.diagnostics[1] - force
    assert np.all(np.abs(error[1:]) > 1e3)  # N: a real push, not a rounding sign
    assert np.all(np.sign(ctl.current[1:]) == np.sign(error[1:]))
    assert np.allclose(ctl.parts.sum(axis=0), ctl.current, rtol=1e-12, atol=0)


def _rated(preset):
    return np.array([t.rated_current_a for t in (preset.motor, preset.cylinder2,
                                                 preset.cylinder3)])


def test_composite_tracks_within_2e3_rad_on_the_physical_plant_at_600kg(feasible):
    """nominal-600kg in physical fidelity, 5 s, with the valves' rating and 50 Hz spool lag:
    RMS from 3 s below 2e-3 rad and peak below 1e-2 rad on every joint (issue 14; 10 s runs
    give about 1e-4 rad RMS, docs/controller.md), no relief or anti-cavitation flow, every
    chamber strictly between tank and supply pressure, the commanded current within the
    valve's rating but in at most 1 % of the steps (issue 26's bound: joint 2's spool lead,
    designed for 25-100 Hz spools, passes the rating in 0.1-0.4 % of the steps at 600 kg)
    and the spool never past its stroke."""
    from hdfrms_mj import api

    result = api.run("nominal-600kg", fidelity="physical", preset="feasible", duration_s=5.0)
    log = result.log
    rated = _rated(feasible)
    assert max(result.metrics["clipped_fraction"]) <= 0.01
    assert np.all(np.abs(log["spool_current"]) <= rated)
    late = log["t"] >= 3.0
    error = (log["theta"] - log["theta_ref"])[late]
    assert np.all(np.sqrt(np.mean(error**2, axis=0)) < 2e-3)
    assert np.all(np.max(np.abs(error), axis=0) < 1e-2)
    assert not np.any(log["pressure_limited"])
    p = log["chamber_pressure"]
    assert p.min() > feasible.fluid.tank_pa and p.max() < feasible.fluid.supply_pa


def test_feasibility_flow_demand_is_what_the_plant_valve_passes(feasible):
    """At the chamber pressures and the current flow_demand gives, the plant's valve passes
    Q1 = A1 v and Q2 = -A2 v to 1e-9 (the orifice's laminar regularisation switched off: the
    tool uses the pure square root, which it matches to 0.1 % at the 3 MPa drops of 600 kg)."""
    from hdfrms_mj.tools.feasibility import flow_demand, inverse_dynamics
    from hdfrms_mj.trajectory import paper_trajectory

    act = ActuatorSet.from_preset(feasible)
    act = act._replace(fluid=act.fluid._replace(laminar=0.0))
    model, valve = actuator_model(feasible), valve_model(feasible)
    t = np.linspace(0.3, 9.7, 7)
    theta, rate, acc = paper_trajectory(t)
    torque, _ = inverse_dynamics(feasible, 600.0, theta, rate, acc)
    flow, drop, current = flow_demand(model, valve, theta, rate, torque)
    assert np.all(drop > 1e6)  # Pa: the 600 kg trajectory leaves a drop on every edge
    for i in range(len(t)):
        for j in range(3):
            _, arm = (0.0, 1.0) if j == 0 else length_and_arm(
                theta[i, j], act.mount_a[j], act.mount_b[j], act.offset[j], 0.0)
            v = arm * rate[i, j]
            p1 = model.supply_pa - drop[i, j] if v >= 0 else model.tank_pa + drop[i, j]
            p2 = (model.area1[j] * p1 - torque[i, j] / arm) / model.area2[j]
            q1, _, q2, _ = hydraulics_physical.port_flows(p1, p2, np.sign(v) * current[i, j],
                                                          act, j)
            assert q1 == pytest.approx(model.area1[j] * v, rel=1e-9)
            assert q2 == pytest.approx(-model.area2[j] * v, rel=1e-9)
            assert flow[i, j] == pytest.approx(model.area1[j] * abs(v), rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("scenario,duration,bound", [("uncertain-600kg", 5.0, 3e-3),
                                                      ("payload-drop-2s", 4.0, 5e-3)])
def test_uncertainty_and_a_payload_drop_on_the_physical_plant(scenario, duration, bound):
    """Issue 14 on the physical plant with its rated, lagging valves: uncertain-600kg tracks
    at RMS from 3 s below 3e-3 rad; after the 600 -> 0 kg drop at 2 s every joint is back
    below 5e-3 rad within 1 s (from 3 s on). No pressure limit hit, at most 1 % of the steps
    clipped."""
    from hdfrms_mj import api

    result = api.run(scenario, fidelity="physical", preset="feasible", duration_s=duration)
    log, m = result.log, result.metrics
    error = (log["theta"] - log["theta_ref"])[log["t"] >= 3.0]
    if scenario == "uncertain-600kg":
        assert np.all(np.sqrt(np.mean(error**2, axis=0)) < bound), m["rmse_steady"]
    else:
        assert np.all(np.max(np.abs(error), axis=0) < bound)
    assert max(m["pressure_limited_fraction"]) == 0.0
    assert max(m["clipped_fraction"]) <= 0.01  # issue 26's bound
