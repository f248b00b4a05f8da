"""Euler-Bernoulli frequency equations of link 3 with a tip mass, and its structural damping.

A uniform beam of length L, mass per length rho, stiffness EI, carrying a tip mass M with
rotary inertia J_tip. With lambda = beta L, mu = M / (rho L), eta = J_tip / (rho L^3) and
s, c = sin, cos lambda, S, C = sinh, cosh lambda:

pinned-free   (sC - cS) + 2 mu lambda sS + 2 eta lambda^3 cC - mu eta lambda^4 (sC - cS) = 0
clamped-free  1 + cC + mu lambda (cS - sC) - eta lambda^3 (sC + cS) + mu eta lambda^4 (1 - cC) = 0

and omega = lambda^2 sqrt(EI / (rho L^4)). The equations are divided by cosh(lambda) before
root finding so that they stay O(1) at large lambda. The zero root of the pinned beam (the
rigid rotation about the pin) is not returned. The plant needs them for the hinges' damping
(:func:`structural_damping_time`); the designer's beam model
(:mod:`hdfrms_mj.design.beam`) builds its mode shapes on them.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import brentq

PINNED = "pinned"
CLAMPED = "clamped"
BOUNDARIES = (PINNED, CLAMPED)


def _frequency_function(boundary: str, mu: float, eta: float):
    def f(lam: float) -> float:
        s, c = math.sin(lam), math.cos(lam)
        # divide by cosh: S/C -> tanh, 1/C -> sech
        t = math.tanh(lam)
        sech = 1.0 / math.cosh(lam)
        if boundary == PINNED:
            sC_cS = s - c * t
            return sC_cS + 2 * mu * lam * s * t + 2 * eta * lam**3 * c - mu * eta * lam**4 * sC_cS
        if boundary == CLAMPED:
            return (
                sech
                + c
                + mu * lam * (c * t - s)
                - eta * lam**3 * (s + c * t)
                + mu * eta * lam**4 * (sech - c)
            )
        raise ValueError(f"boundary must be one of {BOUNDARIES}, not {boundary!r}")

    return f


def eigenvalues(
    boundary: str, mass_ratio: float = 0.0, inertia_ratio: float = 0.0, count: int = 2
) -> np.ndarray:
    """The first ``count`` non-zero roots lambda = beta L of the frequency equation.

    Parameters
    ----------
    boundary : "pinned" or "clamped"
        The root condition (tip free, loaded by the tip mass).
    mass_ratio : float
        mu = M / (rho L), tip mass over beam mass.
    inertia_ratio : float
        eta = J_tip / (rho L^3).
    """
    return np.array(_roots(boundary, float(mass_ratio), float(inertia_ratio), int(count)))


@functools.lru_cache(maxsize=512)
def _roots(boundary: str, mass_ratio: float, inertia_ratio: float, count: int) -> tuple:
    """:func:`eigenvalues`, remembered: each plant and each controller design asks for the same
    few (a scan of 4000 points per root in Python, 35 ms a call)."""
    f = _frequency_function(boundary, mass_ratio, inertia_ratio)
    grid = np.linspace(1e-3, 4.0 * count + 6.0, 4000 * count)
    values = np.array([f(x) for x in grid])
    roots = []
    for i in range(len(grid) - 1):
        if values[i] == 0.0:
            roots.append(grid[i])
        elif values[i] * values[i + 1] < 0:
            roots.append(brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200))
        if len(roots) == count:
            break
    # the pinned beam's rigid rotation (lambda -> 0) is not a bending mode
    roots = [r for r in roots if r > 0.1]
    if len(roots) < count:
        raise RuntimeError("frequency equation: fewer roots than asked for")
    return tuple(roots[:count])


def omega(length_m: float, density_kg_m: float, bending_stiffness_nm2: float, boundary: str,
          mass_ratio: float = 0.0, inertia_ratio: float = 0.0, count: int = 2) -> np.ndarray:
    """Natural angular frequencies (rad/s) of the beam: lambda^2 sqrt(EI / (rho L^4))."""
    lam = eigenvalues(boundary, mass_ratio, inertia_ratio, count)
    scale = math.sqrt(bending_stiffness_nm2 / (density_kg_m * length_m**4))
    return lam**2 * scale


def structural_damping_time(preset) -> float:
    """beta in d = beta k (s): gives link 3's mode 1 (clamped, no payload) the preset's
    damping ratio zeta1, beta = 2 zeta1 / omega1."""
    m = preset.mechanism
    omega1 = omega(m.link3_length_m, m.link3_density_kg_m, m.link3_bending_stiffness_nm2,
                   CLAMPED, 0.0, 0.0, 1)[0]
    return 2.0 * m.link3_damping_ratio / omega1
