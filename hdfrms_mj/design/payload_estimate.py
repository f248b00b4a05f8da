"""The designer's payload estimated from one measurement (the run specification's designer
payload ``estimate``; the suite's composite policy does the same at its first observation).

At rest at theta, cylinder 2 holds the arm: its force F_2 = G1_2(theta, m) / J_2(theta), with
G1_2 the gravity torque of the designer's rigid model, linear in the payload m. The estimate
interpolates F_2 between the designer's holding forces at the ends of ``payload_range``
(0 and 600 kg) and clips to it: the designer's model, the plant's measurement.
"""

from __future__ import annotations

import numpy as np

from hdfrms_mj.design.actuator_model import actuator_model
from hdfrms_mj.design.rigid import rigid_dynamics, rigid_parameters
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.geometry import length_and_arm

PAYLOAD_RANGE_KG = (0.0, 600.0)


def holding_force(preset: Preset, theta, payload_kg: float) -> float:
    """Cylinder 2's force (N) that holds the rigid arm of ``preset`` at rest at theta (rad)."""
    mass, bias, gravity = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
    theta = np.asarray(theta, float)
    rigid_dynamics(theta, np.zeros(3), rigid_parameters(preset, payload_kg), mass, bias,
                   gravity)
    act = actuator_model(preset)
    _, arm = length_and_arm(theta[1], act.mount_a[1], act.mount_b[1], act.mount_offset[1], 0.0)
    return float(gravity[1] / arm)


def estimate_payload(preset: Preset, theta, cylinder2_force_n: float,
                     payload_range=PAYLOAD_RANGE_KG) -> float:
    """The payload (kg) whose holding force at theta matches cylinder 2's measured force."""
    lo, hi = payload_range
    f_lo, f_hi = (holding_force(preset, theta, m) for m in (lo, hi))
    kg = lo + (cylinder2_force_n - f_lo) * (hi - lo) / (f_hi - f_lo)
    return float(np.clip(kg, lo, hi))
