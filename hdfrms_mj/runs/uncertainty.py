"""The paper's uncertainties psi and F of section 5.2 (hazard H10), compiled: the terms both
closed loops add (:class:`~hdfrms_mj.runs.closed_loop.Uncertainty` in the general path, the
fused loop of :mod:`hdfrms_mj.runs.fast_step` with its precomputed draws).

psi goes into the joint dynamics as a joint torque in N m; F into the hydraulic torque
dynamics in sigma1 units, which the loops enter as the valve-current offset F / C~ (see
:mod:`hdfrms_mj.runs.closed_loop`).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def uncertainty_terms(t, r, scale, psi, force):
    """The paper's psi (N m) and F (sigma1 units) at time t for draws r (6,), into psi and
    force (3,) each (section 5.2, hazard H10)."""
    psi[0] = scale * (0.001 * math.sin(1.5 * t) + 0.0004 * r[0])
    psi[1] = scale * (0.0005 * math.cos(t) + 0.0005 * r[1])
    psi[2] = scale * (0.0005 * math.sin(0.5 * t) + 0.0005 * r[2])
    force[0] = scale * (0.001 * math.cos(5 * t) + 0.001 * r[3])
    force[1] = scale * (0.001 * math.sin(3.5 * t) + 0.001 * r[4])
    force[2] = scale * (0.001 * math.sin(4 * t) + 0.001 * r[5])
