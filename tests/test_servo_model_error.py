"""The physical servo on plants it was not designed for (issue 26, item 2): the controller
is built from the `feasible` preset, the plant from the same preset with named parameters
scaled (hdfrms_mj.tools.model_error). Bounds from 3 s: RMS <= 2e-3 rad and peak <= 5e-3 rad
on every joint, no pressure limit hit, at most 1 % of the steps clipped."""

import numpy as np
import pytest

from controllers.servo_physical import FLOW_BOUNDS
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import load_preset
from hdfrms_mj.tools.model_error import plant_preset, run_model_error, summary

pytestmark = pytest.mark.xdist_group("servo_model_error")


def test_plant_errors_scale_the_named_parameters_only():
    design = load_preset("feasible")
    plant = plant_preset(design, {"*.discharge_coefficient": 0.8, "fluid.supply_pa": 0.9,
                                  "spool": 0.5})
    for table in ("motor", "cylinder2", "cylinder3"):
        assert getattr(plant, table).discharge_coefficient == pytest.approx(
            0.8 * getattr(design, table).discharge_coefficient)
        assert getattr(plant, table).spool_bandwidth_hz == 25.0
        assert getattr(plant, table).area1_m2 == getattr(design, table).area1_m2 \
            if table != "motor" else True
    assert plant.fluid.supply_pa == pytest.approx(22.5e6)
    assert plant.fluid.bulk_modulus_pa == design.fluid.bulk_modulus_pa
    with pytest.raises(HdfrmsError, match="names no numeric parameter"):
        plant_preset(design, {"cylinder2.no_such_field": 2.0})


def _check(log):
    m = summary(log)
    assert max(m["rms"]) <= 2e-3, m
    assert max(m["peak"]) <= 5e-3, m
    assert m["pressure_limited"] == 0.0, m
    assert m["clipped"] <= 0.01, m
    return m


def test_every_valve_20_percent_weak_at_0kg_tracks_and_the_estimates_find_it():
    """Every valve's discharge coefficient x0.8 at 0 kg (the designer's model says 1): before
    the flow-gain estimate joint 1 tracked at 1.7e-2 rad RMS (a velocity source with no
    feedback on its flow gain). The estimates are logged and end within 20 % of the true 0.8
    on the motor (its speed excites it all the time)."""
    log, _ = run_model_error("nominal-0kg", {"flow_gain": 0.8}, duration_s=4.0)
    _check(log)
    estimate = log["servo_flow_gain"]
    assert estimate.shape == log["theta"].shape
    assert abs(estimate[-1, 0] - 0.8) <= 0.2 * 0.8, estimate[-1]
    low, high = FLOW_BOUNDS  # the projection's bounds
    assert np.all((estimate[1:] >= low) & (estimate[1:] <= high))


@pytest.mark.slow
@pytest.mark.parametrize("scenario, errors", [
    ("nominal-600kg", {"spool": 0.5}),  # 25 Hz spools where the designer assumes 50
    ("nominal-0kg", {"spool": 2.0}),  # 100 Hz
    ("nominal-600kg", {"flow_gain": 1.2, "supply": 0.9, "bulk": 0.5}),
    ("nominal-0kg", {"friction": 2.0, "leakage": 10.0, "cylinder3.discharge_coefficient": 0.8}),
])
def test_the_servo_holds_on_plants_it_was_not_designed_for(scenario, errors):
    log, _ = run_model_error(scenario, errors, duration_s=4.0)
    _check(log)


def test_without_the_flow_gain_estimate_a_weak_motor_valve_fails_the_bound():
    """The guard of the estimate: frozen (gamma = 0), the same plant as above misses the
    bound on joint 1."""
    log, _ = run_model_error("nominal-0kg", {"motor.discharge_coefficient": 0.8},
                             duration_s=3.5, servo={"flow_adapt": np.zeros(3)})
    assert summary(log)["rms"][0] > 2e-3
