"""Fused compiled steps for the common case: composite controller, paper fidelity, one run.

Each 0.1 ms step is then two compiled calls around mj_step: the controller, the uncertainty's
current offset and the plugin's predict and write (``pre``), and the plugin's commit with the
applied torque and a finiteness check (``post``). Same arithmetic as the general path
(controllers.composite.composite_step, hydraulics_paper.predict/commit), so logs are
identical; it only saves the Python between them.
"""

from __future__ import annotations

import math

from numba import njit

from controllers.composite import composite_step
from hdfrms_mj.plant import hydraulics_paper
from hdfrms_mj.plant.plugin import _applied_torque, _write_actuation


@njit(cache=True)
def pre(t, first, theta, theta_dot, force_meas, hinge, hinge_rate, C, S, L, parts, ctl_current,
        modal, diag, offset, force, current, coef, h, predicted, damping, arm, ctrl,
        dof_damping, load_pressure):
    # the load-pressure reading of the state at t (before this step's current is applied)
    hydraulics_paper.load_pressure(force, current, coef, load_pressure)
    composite_step(t, first, theta[0], theta_dot[0], force_meas, hinge, hinge_rate, C, S, L,
                   parts, ctl_current, modal, diag)
    for j in range(current.shape[1]):
        current[0, j] = ctl_current[j] + offset[j]
    hydraulics_paper.predict(force, theta, current, coef, h, predicted, damping, arm)
    _write_actuation(predicted, damping, arm, ctrl, dof_damping)


@njit(cache=True)
def post(predicted, damping, arm, theta_dot, force, torque) -> bool:
    _applied_torque(predicted, damping, arm, theta_dot, torque)
    hydraulics_paper.commit(predicted, damping, arm, theta_dot, force)
    for j in range(force.shape[1]):
        if not (math.isfinite(force[0, j]) and math.isfinite(theta_dot[0, j])):
            return False
    return True


def entry(fn):
    """The compiled entry point once there is exactly one signature (skips dispatch)."""
    return fn.overloads[fn.signatures[0]].entry_point if len(fn.signatures) == 1 else fn
