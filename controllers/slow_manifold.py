"""The slow subsystem's current I_s2: the slow law's acceleration command through the rigid
model and the slow hydraulic manifold (paper eqs. 30 and 60, in force form).

The paper's I_s2 = g+(x) (theta_dd_d - f(x) + v) with f, g of the SSS (eq. 30) is evaluated
per joint j as

    tau_d = M1 (theta_dd_d + v) + h1 + G1                          (N m; N m for the motor)
    F_d   = J tau_d / (J^2 + delta^2)                               (N; the motor: F_d = tau_d)
    I_s2  = ((K_c + C_tm) F_d + A_p^2 y_dot) / (A_p K_q K_i)       (A)

with M1, h1, G1 the rigid designer model at the measured state (:mod:`hdfrms_mj.design.rigid`),
J = dy/dtheta the moment arm, delta = 0.005 m the damped pseudo-inverse (hazard H3: regular
at J = 0, where the joint cannot be driven), y_dot = J theta_dot the rod speed and A_p by the
sign of the last current. The third line puts the slow hydraulic manifold
F_s = (A_p K_q K_i I - A_p^2 y_dot) / (K_c + C_tm) (paper eq. 19, dF/dt = 0) at F_d. This is
g+(x) with g and f taken at the measured x rather than x_d (near a crossing g(x_d) and g(x)
can have opposite signs, H3).

Two options. ``decouple``: the feedback part v reaches joint j through M1_jj only (collocated,
hence passive on the flexible link), the coupling keeps the feedforward. Velocity-source
joints (whose leakage-damping pole A~^-1 B~ / M1_jj lies beyond the control rate, H12c):
y_dot = J (theta_d_dot + v / k2), the critic's command as a rate correction, with
k2 = 2 omega (1/s). The servo also needs the rate of the pseudo-inverse,
d/dt [J / (J^2 + delta^2)] tau_d (N/s), kept in the record as ``pinv_rate``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from controllers.records import Record, RecordType, define_record
from hdfrms_mj.design.actuator_model import ActuatorModel
from hdfrms_mj.design.decomposition import hydraulic_coefficients
from hdfrms_mj.design.rigid import rigid_dynamics
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.geometry import length_and_arm

PINV_DELTA_M = 0.005  # delta of the damped pseudo-inverse (m)


SLOW_FIELDS = ("rigid", "actuators", "delta", "decouple", "velocity_source", "rate_gain",
               "mass", "bias", "gravity", "torque", "force", "pinv_rate", "area", "current",
               "rod_speed", "reference_speed", "reference_accel")


class SlowManifoldType(RecordType):
    """numba type of :class:`SlowManifold`."""


class SlowManifold(Record):
    """The record of the slow subsystem's current. Constants: ``rigid`` (6,) the rigid
    model's parameters (:func:`hdfrms_mj.design.rigid.rigid_parameters`), ``actuators`` (an
    ActuatorModel), ``delta`` (m), ``decouple``, ``velocity_source`` (3,) bool, ``rate_gain``
    k2 (3,) 1/s. At the last step: the rigid model's ``mass`` M1 (3, 3), ``bias`` h1 (3,) and
    ``gravity`` G1 (3,), and per joint (3,) ``torque`` tau_d (N m), ``force`` F_d (N),
    ``pinv_rate`` (N/s), ``area`` A_p (m^2), ``current`` I_s2 (A), ``rod_speed`` y_dot
    (m/s; rad/s for the motor) that I_s2 supplies (the commanded one at a velocity source)
    and the reference's rod speed ``reference_speed`` J theta_r_dot (m/s; rad/s) and its
    rate ``reference_accel`` J theta_r_ddot (m/s^2; rad/s^2)."""


define_record(SlowManifold, SlowManifoldType, SLOW_FIELDS)


@njit(cache=True)
def _new_slow(*fields):
    return SlowManifold(*fields)


def slow_manifold(rigid, actuators: ActuatorModel, delta: float, decouple: bool,
                  velocity_source, rate_gain) -> SlowManifold:
    """The record, checked."""
    rigid = np.asarray(rigid, float)
    if rigid.shape != (6,):
        raise HdfrmsError(f"slow_manifold: rigid must be the 6 rigid parameters, not shape "
                          f"{rigid.shape}")
    if not delta > 0:
        raise HdfrmsError(f"delta_m = {delta} must be positive (m)")
    source = np.asarray(velocity_source, bool)
    gain = np.asarray(rate_gain, float)
    if source.shape != (3,) or gain.shape != (3,) or not np.all(gain > 0):
        raise HdfrmsError("slow_manifold: velocity_source must be 3 flags and rate_gain 3 "
                          f"positive rates (1/s), not {source.tolist()}, {gain.tolist()}")
    return _new_slow(rigid, actuators, float(delta), bool(decouple), source, gain,
                     np.zeros((3, 3)), *(np.zeros(3) for _ in range(10)))


def velocity_source_joints(preset: Preset, rigid, dt: float) -> np.ndarray:
    """Joints whose leakage-damping pole A~^-1 B~ / M1_jj (1/s) is beyond 1 / dt at the
    largest |J| of the paper's mounts (H12c: 2.4e9 1/s for the motor, 1e3 1/s for the
    cylinders), (3,) bool."""
    theta = np.array([0.0, 0.9, 0.5])  # the largest |J| of the paper's mounts
    hc = hydraulic_coefficients(preset, theta)
    mass, h, g = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
    rigid_dynamics(np.zeros(3), np.zeros(3), np.asarray(rigid, float), mass, h, g)
    pole = hc.leakage_damping / np.maximum(np.diag(mass), 1e-9)
    return pole * dt > 1.0


@njit(cache=True)
def _force(slow, j, theta, theta_dot, tau_d):
    """(F_d, pinv_rate) of joint j for the torque tau_d (see the module docstring)."""
    direct = 1.0 if slow.actuators.direct_drive[j] else 0.0
    a_m, b_m = slow.actuators.mount_a[j], slow.actuators.mount_b[j]
    offset, delta = slow.actuators.mount_offset[j], slow.delta
    _, arm = length_and_arm(theta[j], a_m, b_m, offset, direct)
    if direct > 0.5:
        return tau_d, 0.0, arm
    den = arm * arm + delta * delta
    f_slow = arm * tau_d / den
    # the pseudo-inverse swings through J = 0 faster than any servo error could
    # follow: its rate d/dt [J / (J^2 + delta^2)] tau is fed forward (J_dot from theta_dot)
    th = theta[j] + offset
    yy = math.sqrt(a_m * a_m + b_m * b_m + 2 * a_m * b_m * math.cos(th))
    djdth = -a_m * b_m * math.cos(th) / yy - (a_m * b_m * math.sin(th)) ** 2 / yy**3
    pinv_rate = tau_d * djdth * theta_dot[j] * (delta * delta - arm * arm) / (den * den)
    return f_slow, pinv_rate, arm


@njit(cache=True)
def slow_step(slow, theta, theta_dot, accel, accel_d, rate_d, v, last_current):
    """I_s2 and its intermediate values for every joint into the record (see the module
    docstring), for the acceleration command ``accel`` (3,) rad/s^2; ``accel_d``, ``rate_d``
    the reference's, ``v`` the slow law's command, ``last_current`` the last step's (A)."""
    rigid_dynamics(theta, theta_dot, slow.rigid, slow.mass, slow.bias, slow.gravity)
    for j in range(3):
        tau_d = slow.bias[j] + slow.gravity[j]
        for k in range(3):
            if slow.decouple and k != j:
                # feedback through the joint's own inertia only: collocated, hence passive
                # on the flexible link; the coupling keeps the feedforward part
                tau_d += slow.mass[j, k] * (accel[k] - (accel[k] - accel_d[k]))
            else:
                tau_d += slow.mass[j, k] * accel[k]
        f_slow, pinv_rate, arm = _force(slow, j, theta, theta_dot, tau_d)
        ap = slow.actuators.area1[j] if last_current[j] >= 0.0 else slow.actuators.area2[j]
        if slow.velocity_source[j]:
            # velocity-source joint: keep the valve's leakage damping on the rate error
            # and command the rate; v / k2 is the critic's command as a rate correction
            ydot = arm * (rate_d[j] + v[j] / slow.rate_gain[j])
        else:
            ydot = arm * theta_dot[j]
        slow.current[j] = (slow.actuators.leakage[j] * f_slow + ap * ap * ydot) \
            / (ap * slow.actuators.flow_gain[j])
        slow.torque[j], slow.force[j], slow.pinv_rate[j], slow.area[j] = \
            tau_d, f_slow, pinv_rate, ap
        slow.rod_speed[j] = ydot
        slow.reference_speed[j] = arm * rate_d[j]
        slow.reference_accel[j] = arm * accel_d[j]
