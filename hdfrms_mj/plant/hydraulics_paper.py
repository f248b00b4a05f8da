"""Paper fidelity: the load-pressure model of the valve-controlled cylinders and motor.

Paper eqs. 11-17 with signs restored, written for the actuator force
F = A_p P_L (hazard H2) so that the state is continuous across the asymmetric-area switch and
J -> 0 is harmless (:func:`force_law`, which the AMM plant and the design AMM call too):

    dF/dt = c [A_p K_q K_i I - (K_c + C_tm) F - A_p^2 dy/dt],   c = 4 beta_e / V_t,
    A_p = A1 if I >= 0 else A2,   tau = J F,   P_L = F / A_p,

with dy/dt = J dtheta/dt; the motor is the same with A_p = D and J = 1 (tau = D P_L).
K_q is constant at its P_L = 0 value (the printed sqrt(P_s - P_L) is not real once
P_L > P_s, H4); there is no pressure limit.

Time stepping (H2b). The oil column of the motor reaches omega dt = 6.6 at dt = 0.1 ms, so
the pressure-velocity coupling cannot be explicit. Over a step, with I and A_p held, the
exact solution of the leakage term and an implicit (end-of-step) velocity give

    F+ = e F + phi c A_p K_q K_i I - phi c A_p^2 ydot+,   e = exp(-a h), phi = (1 - e) / a,

a = c (K_c + C_tm). This is affine in the end-of-step velocity: F+ = F* - d ydot+. The plant step
hands F* to MuJoCo as the actuator force and J^2 d as joint damping, which MuJoCo's
``discrete`` integrator treats implicitly; so the coupled pressure-joint update is one
implicit (backward-Euler-type) step, stable for any oil stiffness, and exact for the pressure
when the joint is held still (the closed-form first-order response).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdfrms_mj.plant.geometry import length_and_arm


def force_law(stiffness, area, flow_gain, leakage, current, force, arm, rate):
    """The paper-fidelity force law, the one place it is written (paper eqs. 11-15 in force
    form, hazard H2), and its coefficients:

        dF/dt = c [A_p K_q K_i I - (K_c + C_tm) F - A_p^2 J dtheta/dt]

    ``stiffness`` c = 4 beta_e / V_t (Pa/m^3; or h c, for the change over a step h at this
    rate), ``area`` A_p (:func:`piston_area`: A1 for I >= 0, A2 else; the motor's D),
    ``flow_gain`` K_q K_i (m^3/(s A)), ``leakage`` K_c + C_tm (m^3/(Pa s)), ``current`` I (A),
    ``force`` F (N; N m for the motor), ``arm`` J (m/rad; 1 for the motor), ``rate``
    dtheta/dt (rad/s): scalars or numpy arrays alike (and, compiled, :data:`force_law_jit`).

    Returns (dF/dt, (c A_p K_q K_i, c (K_c + C_tm), c A_p^2 J)): the rate and the law's
    coefficients of I, -F and -dtheta/dt (it is linear in them with A_p held), which the
    implicit and exact steps build on (:func:`predict`, the AMM plant's step); the design
    AMM integrates the rate (:func:`hdfrms_mj.design.amm.simulate_hydraulic`).
    """
    rate_of_force = stiffness * (area * flow_gain * current - leakage * force
                                 - area * area * arm * rate)
    return rate_of_force, (stiffness * area * flow_gain, stiffness * leakage,
                           stiffness * area * area * arm)


# the same law for compiled code (inlined: what a caller does not use is not computed)
force_law_jit = njit(cache=True, inline="always")(force_law)


@njit(cache=True, inline="always")
def piston_area(act, j: int, current: float) -> float:
    """A_p: A1 for I >= 0, A2 otherwise (the paper's switch)."""
    return act.area1[j] if current >= 0.0 else act.area2[j]


@njit(cache=True, inline="always")
def predict(force, theta, current, act, h, out_force, out_damping, out_arm):
    """F* and d per actuator for the coming step (F+ = F* - d ydot+), and J.

    Shapes: force, theta, current, outputs (B, n); act an :class:`ActuatorSet` of n; h in s.
    """
    nb = force.shape[0]
    for b in range(nb):
        for j in range(force.shape[1]):
            i = current[b, j]
            ap = piston_area(act, j, i)
            c = act.stiffness[j]
            a = force_law_jit(c, ap, act.flow_gain[j], act.kct[j], i, force[b, j], 1.0,
                              0.0)[1][1]  # c (K_c + C_tm)
            if a > 0.0:
                e = np.exp(-a * h)
                phi = -np.expm1(-a * h) / a
            else:
                e = 1.0
                phi = h
            _, arm = length_and_arm(theta[b, j], act.mount_a[j], act.mount_b[j],
                                    act.offset[j], act.direct[j])
            # the law's coefficients over the step: phi c A_p K_q K_i and phi c A_p^2
            gain, _, damping = force_law_jit(phi * c, ap, act.flow_gain[j], act.kct[j], i,
                                             force[b, j], 1.0, 0.0)[1]
            out_force[b, j] = e * force[b, j] + gain * i
            out_damping[b, j] = damping
            out_arm[b, j] = arm


@njit(cache=True, inline="always")
def commit(predicted_force, damping, arm, theta_dot_new, force):
    """F+ = F* - d J dtheta+ (the force MuJoCo applied over the step); written to force."""
    nb = force.shape[0]
    for b in range(nb):
        for j in range(force.shape[1]):
            force[b, j] = predicted_force[b, j] - damping[b, j] * arm[b, j] * theta_dot_new[b, j]


@njit(cache=True)
def load_pressure(force, current, act, out):
    """P_L = F / A_p (Pa)."""
    for b in range(force.shape[0]):
        for j in range(force.shape[1]):
            out[b, j] = force[b, j] / piston_area(act, j, current[b, j])


def closed_form_force(force0, current, act, j, t, ydot=0.0):
    """Exact F(t) of actuator j with I, A_p and dy/dt constant: the first-order response
    (for tests)."""
    ap = act.area1[j] if current >= 0 else act.area2[j]
    # the law's rate is zero at the steady force: c K_ct F_steady = c [A_p K I - A_p^2 ydot]
    c = act.stiffness[j]
    rate_at_zero, (_, a, _) = force_law(c, ap, act.flow_gain[j], act.kct[j], current, 0.0,
                                        1.0, ydot)
    steady = rate_at_zero / a
    return steady + (force0 - steady) * np.exp(-a * np.asarray(t))
