"""Independent joint PID on the valve currents: the baseline industry would use.

I_j = s_j I_ref,j [K_p e_j + K_i int e_j + K_d e_j_dot],  e = theta_d - theta,

with I_ref the peak-flow currents (H13), gains fixed (no model, no scheduling) and the sign
s_j = -sign(J_j) fixed at the initial pose: with the paper's collinear mounts J changes sign
at theta = 0, where this fixed-sign loop turns into positive feedback (hazard H3). The valve
is a velocity source (the leakage is tiny), so K_p in 1/rad sets a bandwidth of about
K_p theta_dot_peak.

The reference: the paper's sinusoid by default, or any reference with ``at(t)`` giving
(theta_d, rate, acceleration), e.g. the piecewise references of :mod:`hdfrms_mj.references`
(moves, waypoints, tip paths, CSV samples); the PID reads theta_d and its rate (K_d).
"""

from __future__ import annotations

import numpy as np

from controllers.measurement import Measurement, SinusoidReference
from hdfrms_mj.design.actuator_model import actuator_model, moment_arms
from hdfrms_mj.design.decomposition import peak_flow_currents
from hdfrms_mj.params import Preset


class PIDController:
    """The independent-joint PID of the module docstring (currents in A)."""

    name = "pid"

    def __init__(self, preset: Preset, reference=None,
                 kp=(13.0, 16.0, 40.0), ki=(20.0, 20.0, 40.0), kd=(0.0, 0.0, 0.0),
                 dt: float = 1e-4):
        self.reference = reference or SinusoidReference.paper()
        self.i_ref = peak_flow_currents(preset)
        self.actuators = actuator_model(preset)
        self.kp, self.ki, self.kd = (np.asarray(g, float) for g in (kp, ki, kd))
        self.dt = dt
        self.parts = np.zeros((3, 3))
        self.reset()

    def reset(self, theta0=None) -> None:
        """A fresh run; the signs s_j from the moment arms at theta0 (rad)."""
        self.integral = np.zeros(3)
        self.hold = np.zeros(3)
        self.sign = np.ones(3)
        if theta0 is not None:
            arm = moment_arms(self.actuators, theta0)
            self.sign[:] = np.where(arm >= 0, 1.0, -1.0)

    def set_holding(self, current) -> None:
        """The holding current at the start (what a commissioning engineer would trim)."""
        self.hold = np.asarray(current, float).copy()

    def __call__(self, t: float, m: Measurement) -> np.ndarray:
        th_d, rate_d, _ = self.reference.at(t)
        e = th_d - m.theta
        self.integral += self.dt * e
        u = self.kp * e + self.ki * self.integral + self.kd * (rate_d - m.theta_dot)
        current = self.hold + self.sign * self.i_ref * u
        self.parts[:] = 0.0
        self.parts[0] = current
        return current
