"""The batch least-squares law of the critic's learning (``ls``, policy iteration; the design
and the record in :mod:`controllers.critic_learning`), compiled.

Per learning joint j, over ``window_s`` of the joint's unpaused data: S_j = sum eta_j eta_j^T,
b_j = -sum eta_j c_j, the fit w_LS = S_j^-1 b_j (Jacobi-scaled, ridge 1e-6 toward w_j), then
w_j <- w_j + a A (w_LS - w_j) and a new window. a is the trust region on the policy: the
joint's policy near the origin is a PD law mu_j = -(k_p e_j + k_d e_j') whose gains are
linear in the joint's weights, G = sum_k w_k g_k (``gain_map``, each gain over its value at
w*), and a = min(1, rho ||G(w)|| / ||G(w_LS) - G(w)||) (rho = ``gain_step``; 0: no limit)
keeps each window's change of the gains within rho of their size. Kleinman's first steps
from a weak start are high-gain policies (from 0.2 w*: a rate gain 4.6x w*'s); damped they
become a sequence of policies whose gains grow by at most 1 + rho a window. The convex
combination of two stabilising PD laws of a double integrator is stabilising, so the damped
iteration keeps policy iteration's guarantee; near w* the steps are small and undamped.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NORMALISE_FLOOR = 1e-4  # z units: errors of ~5e-5 rad along a unit


@njit(cache=True)
def _solve(learn, w, joint):
    """w_LS = S^-1 b over joint ``joint``'s learning units (Jacobi-scaled, ridge 1e-6 toward
    w) into learn.solution; False where S is not positive definite (collinear data)."""
    a, units = learn.work, learn.design.unit_joint
    n = 0
    idx = np.empty(8, np.int64)
    for k in range(8):
        if units[k] == joint:
            if not learn.info[k, k] > 0.0:
                return False
            idx[n] = k
            n += 1
    for r in range(n):
        dr = math.sqrt(learn.info[idx[r], idx[r]])
        for c in range(n):
            a[r, c] = learn.info[idx[r], idx[c]] / (dr * math.sqrt(learn.info[idx[c], idx[c]]))
        a[r, r] += 1e-6
        a[r, 8] = learn.target[idx[r]] / dr + 1e-6 * w[idx[r]] * dr
    for c in range(n):  # elimination: the scaled S is symmetric positive definite
        if not a[c, c] > 1e-6:  # collinear data (its scaled pivot): too little excitation
            return False
        for r in range(c + 1, n):
            f = a[r, c] / a[c, c]
            for k in range(c, n):
                a[r, k] -= f * a[c, k]
            a[r, 8] -= f * a[c, 8]
    for r in range(n - 1, -1, -1):
        s = a[r, 8]
        for k in range(r + 1, n):
            s -= a[r, k] * a[k, 8]
        a[r, 8] = s / a[r, r]
    for r in range(n):
        learn.solution[idx[r]] = a[r, 8] / math.sqrt(learn.info[idx[r], idx[r]])
        if not math.isfinite(learn.solution[idx[r]]):
            return False
    return True


@njit(cache=True)
def gain_step_fraction(d, w, target, joint):
    """The trust region's step fraction a of joint ``joint`` (module docstring)."""
    if d.gain_step <= 0.0:
        return 1.0
    old_p, old_d, dp, dd = 0.0, 0.0, 0.0, 0.0
    for k in range(8):
        if d.unit_joint[k] == joint:
            old_p += w[k] * d.gain_map[k, 0]
            old_d += w[k] * d.gain_map[k, 1]
            dp += (target[k] - w[k]) * d.gain_map[k, 0]
            dd += (target[k] - w[k]) * d.gain_map[k, 1]
    change = math.sqrt(dp * dp + dd * dd)
    limit = d.gain_step * math.sqrt(old_p * old_p + old_d * old_d)
    return 1.0 if change <= limit else limit / change


@njit(cache=True)
def _sample_weight(d, critic, e, joint):
    """1 / (floor^2 + sum_k z_k^2)^2 over the joint's units (z_k = u_k'e / c_k), or 1 where
    ``normalise`` is off: each sample's equation is homogeneous of degree 2 in e, so this
    weighs all samples alike rather than by |e|^4 (which lets a crossing's excursion, where
    S(z) departs most from z^2, dominate a window)."""
    if not d.normalise:
        return 1.0
    r2 = 0.0
    for k in range(8):
        if d.unit_joint[k] == joint:
            z = 0.0
            for i in range(6):
                z += critic.directions[k, i] * e[i]
            z /= critic.scales[k]
            r2 += z * z
    r2 += NORMALISE_FLOOR * NORMALISE_FLOOR
    return 1.0 / (r2 * r2)


@njit(cache=True)
def batch_step(learn, adp, e, dt):
    """The batch least squares per learning joint: accumulate S, b over window_s of the
    joint's unpaused data, then w <- w + a A (w_LS - w) (a: the trust region) and a new
    window."""
    d, w = learn.design, adp.critic_weights
    for j in range(3):
        if not d.learns[j] or learn.paused[j]:
            continue
        q = _sample_weight(d, adp.design, e, j)
        for k in range(8):
            if d.unit_joint[k] == j:
                learn.target[k] -= q * adp.eta[k] * learn.cost[j]
                for i in range(8):
                    if d.unit_joint[i] == j:
                        learn.info[k, i] += q * adp.eta[k] * adp.eta[i]
        learn.samples[j] += 1
        if learn.samples[j] * dt < d.window_s:
            continue
        if _solve(learn, w, j):
            step = min(d.rate, 1.0) * gain_step_fraction(d, w, learn.solution, j)
            for k in range(8):
                if d.unit_joint[k] == j:
                    w[k] += step * (learn.solution[k] - w[k])
            learn.updates[j] += 1
        for k in range(8):
            if d.unit_joint[k] == j:
                learn.target[k] = 0.0
                for i in range(8):
                    learn.info[k, i] = 0.0
        learn.samples[j] = 0
