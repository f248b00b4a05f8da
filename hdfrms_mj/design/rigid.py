"""The rigid 3-DOF arm in closed form: M1(theta), its Coriolis terms and G1(theta).

This is the assumed-mode model at q = 0 (paper's SSS, eq. 30: M1(theta, 0), G1(theta, theta_d,
0, 0)), written out so that a controller can evaluate it every 0.1 ms step in well under a
microsecond (numba). With

    base  = rho2 L2^3 / 6 + m3 L2^2 / 2 + rho3 L3 L2^2 / 2 + M L2^2 / 2
    cross = rho3 L2 L3^2 / 2 + M L2 L3
    own   = M L3^2 / 2 + rho3 L3^3 / 6

(the paper's eq. 3 coefficients, see tests/test_amm.py) the kinetic energy gives

    M11 = I0 + 2 base s2^2 + 2 own s23^2 + 2 cross s2 s23,   M12 = M13 = 0,
    M22 = 2 (base + own + cross c3),   M23 = 2 own + cross c3,   M33 = 2 own,

and V = a2 c2 + a3 c23 + const, a2 = (rho2 L2 / 2 + rho3 L3 + m3 + M) g L2,
a3 = (M L3 + rho3 L3^2 / 2) g, so G1 = dV/dtheta = [0, -a2 s2 - a3 s23, -a3 s23].
The Coriolis and centripetal vector is h_i = sum_jk (dM_ij/dth_k - 1/2 dM_jk/dth_i) thd_j thd_k.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hdfrms_mj.params import Preset

# indices of the parameter vector
P_I0, P_BASE, P_CROSS, P_OWN, P_A2, P_A3 = range(6)


def rigid_parameters(preset: Preset, payload_kg: float) -> np.ndarray:
    """The six constants of the closed form for a preset and payload."""
    m = preset.mechanism
    L1, L2, L3 = m.link1_length_m, m.link2_length_m, m.link3_length_m
    r1, r2 = m.link1_radius_top_m, m.link1_radius_bottom_m
    rho1, rho2, rho3 = m.link1_density_kg_m, m.link2_density_kg_m, m.link3_density_kg_m
    m2, m3, M, g = m.joint2_actuator_mass_kg, m.joint3_actuator_mass_kg, payload_kg, m.gravity_m_s2
    out = np.empty(6)
    out[P_I0] = rho1 * L1 * (r1**2 + r1 * r2 + r2**2) / 6.0 + m2 * r1**2
    out[P_BASE] = rho2 * L2**3 / 6 + m3 * L2**2 / 2 + rho3 * L3 * L2**2 / 2 + M * L2**2 / 2
    out[P_CROSS] = rho3 * L2 * L3**2 / 2 + M * L2 * L3
    out[P_OWN] = M * L3**2 / 2 + rho3 * L3**3 / 6
    out[P_A2] = (rho2 * L2 / 2 + rho3 * L3 + m3 + M) * g * L2
    out[P_A3] = (M * L3 + rho3 * L3**2 / 2) * g
    return out


@njit(cache=True)
def rigid_dynamics(theta, theta_dot, p, mass, bias, gravity):
    """Fill mass (3, 3), bias h (3,) and gravity G1 (3,) at (theta, theta_dot)."""
    th2, th3 = theta[1], theta[2]
    s2, c2 = math.sin(th2), math.cos(th2)
    s3, c3 = math.sin(th3), math.cos(th3)
    s23, c23 = math.sin(th2 + th3), math.cos(th2 + th3)
    base, cross, own = p[P_BASE], p[P_CROSS], p[P_OWN]
    mass[0, 0] = p[P_I0] + 2 * base * s2 * s2 + 2 * own * s23 * s23 + 2 * cross * s2 * s23
    mass[0, 1] = mass[1, 0] = 0.0
    mass[0, 2] = mass[2, 0] = 0.0
    mass[1, 1] = 2 * (base + own + cross * c3)
    mass[1, 2] = mass[2, 1] = 2 * own + cross * c3
    mass[2, 2] = 2 * own
    # derivatives of M (only M11, M22, M23 depend on the angles)
    d11_2 = 4 * base * s2 * c2 + 4 * own * s23 * c23 + 2 * cross * (c2 * s23 + s2 * c23)
    d11_3 = 4 * own * s23 * c23 + 2 * cross * s2 * c23
    d22_3 = -2 * cross * s3
    d23_3 = -cross * s3
    w1, w2, w3 = theta_dot[0], theta_dot[1], theta_dot[2]
    # h_i = sum_jk (dM_ij/dk - 1/2 dM_jk/di) w_j w_k
    bias[0] = d11_2 * w1 * w2 + d11_3 * w1 * w3
    bias[1] = (d22_3 * w2 * w3 + d23_3 * w3 * w3) - 0.5 * d11_2 * w1 * w1
    bias[2] = d23_3 * w2 * w3 - 0.5 * (d11_3 * w1 * w1 + d22_3 * w2 * w2 + 2 * d23_3 * w2 * w3)
    gravity[0] = 0.0
    gravity[1] = -p[P_A2] * s2 - p[P_A3] * s23
    gravity[2] = -p[P_A3] * s23
