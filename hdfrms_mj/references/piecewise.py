"""Piecewise-polynomial joint references: breakpoints and quintic coefficients per joint.

Every reference kind other than the paper's sinusoid compiles to one
:class:`PiecewiseReference`: breakpoints t_0 < t_1 < ... < t_m (s) and, per joint j and piece
k, the coefficients c[j, k, 0..5] of theta_j(t) = sum_i c[j, k, i] (t - t_k)^i (rad) on
[t_k, t_{k+1}]. Before t_0 and after t_m the reference holds its end value at rest (the
builders start and end every reference at rest, so that hold is continuous). The compiled
controller evaluates the same arrays (:func:`controllers.measurement.reference_step`) by
Horner's rule with no Python on the hot path.

Two builders: :func:`quintic_move` (rest to rest, theta_a + (theta_b - theta_a)
(10 s^3 - 15 s^4 + 6 s^5), s = (t - t_a) / T: rate and acceleration zero at both ends,
peak rate 15 D / (8 T), peak acceleration 10 D / (sqrt(3) T^2)) and :func:`rest_spline` (the
quintic interpolating spline through knots, rate and acceleration zero at its two ends:
C^4 inside, hence theta, its rate, acceleration, jerk and snap continuous at every knot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_interp_spline

from hdfrms_mj.errors import HdfrmsError

DEGREE = 5
PEAK_RATE = 15.0 / 8.0  # of a quintic move: D / T times this
PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # D / T^2 times this
MAX_PIECES = 200_000  # a reference of more pieces is refused (memory, one line)


@dataclass(frozen=True, eq=False)
class PiecewiseReference:
    """theta_d(t) as quintic pieces (see the module docstring); ``moves``: the (start, stop)
    times (s) of the motions between rests, for metrics over the moves; ``kind`` and
    ``description``: what it was built from (printed in reports)."""

    breaks: np.ndarray  # (m + 1,) s, increasing
    coeffs: np.ndarray  # (3, m, 6) rad / s^i, ascending powers
    moves: tuple = ()
    kind: str = "piecewise"
    description: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        b, c = np.asarray(self.breaks, float), np.asarray(self.coeffs, float)
        if b.ndim != 1 or len(b) < 2 or np.any(np.diff(b) <= 0) or not np.all(np.isfinite(b)):
            raise HdfrmsError("a piecewise reference needs at least 2 increasing breakpoints")
        if c.shape != (3, len(b) - 1, DEGREE + 1) or not np.all(np.isfinite(c)):
            raise HdfrmsError(f"a piecewise reference needs coefficients (3, {len(b) - 1}, 6), "
                              f"not {c.shape} (or they are not finite)")
        if len(b) - 1 > MAX_PIECES:
            raise HdfrmsError(f"a reference of {len(b) - 1} pieces is too long (at most "
                              f"{MAX_PIECES})")
        object.__setattr__(self, "breaks", np.ascontiguousarray(b))
        object.__setattr__(self, "coeffs", np.ascontiguousarray(c))

    @property
    def start_s(self) -> float:
        return float(self.breaks[0])

    @property
    def end_s(self) -> float:
        return float(self.breaks[-1])

    def derivatives(self, t, order: int = 2):
        """theta_d and its derivatives up to ``order`` (<= 5) at times t: a list of arrays
        (..., 3), rad / s^i."""
        t = np.asarray(t, float)
        b, c = self.breaks, self.coeffs
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
        x = np.clip(t, b[0], b[-1]) - b[k]
        resting = (t < b[0]) | (t > b[-1])
        out = []
        for n in range(order + 1):
            value = np.zeros(t.shape + (3,))
            for j in range(3):  # Horner per joint on gathered (...) arrays: O(len(t)) memory
                v = np.zeros(t.shape)
                for i in range(DEGREE, n - 1, -1):
                    v = v * x + c[j, k, i] * (math.factorial(i) / math.factorial(i - n))
                value[..., j] = v
            if n > 0:  # at rest outside [t_0, t_m]
                value[resting] = 0.0
            out.append(value)
        return out

    def at(self, t):
        """(theta_d, rate, acceleration) at times t, each (..., 3): rad, rad/s, rad/s^2."""
        theta, rate, acc = self.derivatives(t, 2)
        return theta, rate, acc


def hold_piece(theta, duration_s: float) -> np.ndarray:
    """(3, 1, 6): theta (rad) held for a piece."""
    del duration_s
    c = np.zeros((3, 1, DEGREE + 1))
    c[:, 0, 0] = theta
    return c


def quintic_move(theta_a, theta_b, duration_s: float) -> np.ndarray:
    """(3, 1, 6): the rest-to-rest quintic from theta_a to theta_b (rad) in duration_s (s)."""
    a, d = np.asarray(theta_a, float), np.asarray(theta_b, float) - np.asarray(theta_a, float)
    T = float(duration_s)
    c = np.zeros((3, 1, DEGREE + 1))
    c[:, 0, 0] = a
    c[:, 0, 3] = 10 * d / T**3
    c[:, 0, 4] = -15 * d / T**4
    c[:, 0, 5] = 6 * d / T**5
    return c


def move_duration(distance, max_rate, max_accel) -> float:
    """The shortest quintic move (s) over ``distance`` (rad or m, per joint) within the peak
    rate and acceleration limits (per joint): max over joints of 15 D / (8 v) and
    sqrt(10 D / (sqrt 3 a))."""
    d = np.abs(np.asarray(distance, float))
    t_rate = PEAK_RATE * d / np.asarray(max_rate, float)
    t_acc = np.sqrt(PEAK_ACCEL * d / np.asarray(max_accel, float))
    return float(max(np.max(t_rate), np.max(t_acc)))


def rest_spline(knots, values) -> np.ndarray:
    """(3, m, 6): the quintic interpolating spline through ``values`` (n, 3) at ``knots``
    (n,), rate and acceleration zero at both ends; m = n - 1 pieces on the knots."""
    x = np.asarray(knots, float)
    y = np.asarray(values, float)
    if len(x) == 2:  # the spline of two knots is the quintic move
        return quintic_move(y[0], y[1], x[1] - x[0])
    zero = np.zeros(3)
    ends = [(1, zero), (2, zero)]
    spline = make_interp_spline(x, y, k=DEGREE, bc_type=(ends, ends), axis=0)
    return taylor_coefficients(spline, x)


def taylor_coefficients(spline, x) -> np.ndarray:
    """(3, m, 6): the pieces of a quintic spline whose knots are x: c_i = f^(i)(x_k) / i!
    at each piece's left end (exact for a polynomial of degree 5)."""
    left = x[:-1]
    c = np.empty((3, len(left), DEGREE + 1))
    for i in range(DEGREE + 1):
        c[:, :, i] = (spline(left, nu=i) / math.factorial(i)).T
    return c


def concatenate(pieces, durations, start_s: float = 0.0):
    """(breaks, coeffs) of consecutive blocks: ``pieces`` (3, m_i, 6) each and their piece
    durations ``durations`` (m_i,) each (s)."""
    steps = np.concatenate([np.asarray(d, float) for d in durations])
    breaks = start_s + np.concatenate([[0.0], np.cumsum(steps)])
    return breaks, np.concatenate(pieces, axis=1)
