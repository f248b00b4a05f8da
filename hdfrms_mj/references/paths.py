"""Builders of piecewise references: joint moves and waypoints, tip paths, sampled tables.

- :func:`joint_moves`: from a start, a list of moves (target, duration, dwell at the
  target). A move whose dwell is 0 (and is not the last) passes its target without
  stopping: the targets between two rests are joined by one quintic spline
  (:func:`~hdfrms_mj.references.piecewise.rest_spline`, C^4, at rest at both rests); a move
  between two rests is the rest-to-rest quintic. Rate and acceleration are therefore
  continuous everywhere, zero at every rest.
- :func:`tip_path`: straight lines and arcs of the tip (m), each at rest at its ends, the
  path parameter s(t) the rest-to-rest quintic; the joint reference is the inverse
  kinematics (:mod:`hdfrms_mj.references.kinematics`) sampled every ``sample_s`` and joined
  by the quintic spline, refined (halved spacing) until forward kinematics of the joint
  reference lies within :data:`TIP_TOLERANCE_M` of the path at 9 points in every piece.
- :func:`sampled_table`: the quintic spline through samples (t, theta), at rest at both
  ends; with ``smoothing_lam`` the samples are first replaced by the penalised cubic
  smoothing spline's values (:func:`scipy.interpolate.make_smoothing_spline`, lam in s^3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import Preset
from hdfrms_mj.references import kinematics
from hdfrms_mj.references.piecewise import (
    MAX_PIECES,
    PiecewiseReference,
    concatenate,
    hold_piece,
    rest_spline,
)

TIP_TOLERANCE_M = 1e-9
MAX_REFINE = 5


@dataclass(frozen=True)
class Move:
    """One move: ``target`` (3,) rad (joints) or m (tip), ``duration_s``, ``dwell_s`` at
    the target; a tip arc passes ``via`` (3,) m."""

    target: tuple
    duration_s: float
    dwell_s: float = 0.0
    via: tuple | None = None


def _runs(moves) -> list[list[int]]:
    """The moves grouped between rests: a run ends at a move with a dwell or the last."""
    runs, current = [], []
    for i, mv in enumerate(moves):
        current.append(i)
        if mv.dwell_s > 0 or i == len(moves) - 1:
            runs.append(current)
            current = []
    return runs


def joint_moves(start, moves, start_s: float = 0.0, kind: str = "waypoints",
                description: str = "") -> PiecewiseReference:
    """The joint reference of ``moves`` (:class:`Move`, targets in rad) from ``start`` (3,)
    rad after resting ``start_s`` (s); see the module docstring."""
    if not moves:
        raise HdfrmsError("a joint reference needs at least one move")
    pieces, durations, spans = [], [], []
    t = 0.0
    if start_s > 0:
        pieces.append(hold_piece(start, start_s))
        durations.append([start_s])
        t = start_s
    here = np.asarray(start, float)
    for run in _runs(moves):
        knots = np.concatenate([[0.0], np.cumsum([moves[i].duration_s for i in run])])
        values = np.vstack([here] + [np.asarray(moves[i].target, float) for i in run])
        pieces.append(rest_spline(knots, values))
        durations.append(np.diff(knots))
        spans.append((t, t + knots[-1]))
        t += knots[-1]
        here = values[-1]
        dwell = moves[run[-1]].dwell_s
        pieces.append(hold_piece(here, dwell if dwell > 0 else 1.0))
        durations.append([dwell if dwell > 0 else 1.0])
        t += dwell if dwell > 0 else 1.0
    breaks, coeffs = concatenate(pieces, durations)
    return PiecewiseReference(breaks, coeffs, tuple(spans), kind, description)


def _arc(p0, via, p1):
    """(centre, e1, e2, radius, angle) of the circle through p0, via, p1, walked from p0
    through via to p1."""
    a, b = via - p0, p1 - p0
    n = np.cross(a, b)
    nn = float(n @ n)
    if nn < 1e-18 * max(1e-30, float(a @ a) * float(b @ b)):
        raise HdfrmsError(f"arc through {np.round(p0, 4).tolist()}, "
                          f"{np.round(via, 4).tolist()}, {np.round(p1, 4).tolist()} m: the "
                          "three points are on one line (no circle)")
    centre = p0 + np.cross(float(a @ a) * b - float(b @ b) * a, n) / (2 * nn)
    radius = float(np.linalg.norm(p0 - centre))
    e1 = (p0 - centre) / radius
    e2 = np.cross(n / math.sqrt(nn), e1)
    q = p1 - centre
    angle = math.atan2(float(q @ e2), float(q @ e1)) % (2 * math.pi)
    return centre, e1, e2, radius, angle


def _segment(p0, mv: Move):
    """A function s -> tip points (len(s), 3) of one move, and its length (m)."""
    p1 = np.asarray(mv.target, float)
    if mv.via is None:
        return (lambda s: p0 + np.outer(s, p1 - p0)), float(np.linalg.norm(p1 - p0))
    centre, e1, e2, radius, angle = _arc(p0, np.asarray(mv.via, float), p1)
    return (lambda s: centre + radius * (np.outer(np.cos(angle * s), e1)
                                         + np.outer(np.sin(angle * s), e2))), radius * angle


def segment_length(start, mv: Move) -> float:
    """The length (m) of a tip move from ``start``."""
    return _segment(np.asarray(start, float), mv)[1]


def _profile(tau):
    """The rest-to-rest quintic s(tau) on [0, 1]."""
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def tip_segment_joints(preset, path, duration_s, sample_s, branch, where):
    """(knot times, pieces, worst FK error m) of one tip move sampled every <= sample_s,
    refined until forward kinematics is within :data:`TIP_TOLERANCE_M`."""
    pieces = max(2, math.ceil(duration_s / sample_s))
    for _ in range(MAX_REFINE + 1):
        if pieces > MAX_PIECES:
            raise HdfrmsError(f"{where}: a tip move of {duration_s:g} s needs more than "
                              f"{MAX_PIECES} pieces (a longer sample_s, or shorter moves)")
        knots = np.linspace(0.0, duration_s, pieces + 1)
        theta = kinematics.inverse_kinematics(preset, path(_profile(knots / duration_s)),
                                              branch, where)
        coeffs = rest_spline(knots, theta)
        ref = PiecewiseReference(knots, coeffs)
        fine = (knots[:-1, None] + np.linspace(0, 1, 11)[1:-1] * np.diff(knots)[:, None])
        fine = fine.ravel()
        error = np.max(np.linalg.norm(kinematics.tip_position(preset, ref.at(fine)[0])
                                      - path(_profile(fine / duration_s)), axis=-1))
        if error <= TIP_TOLERANCE_M:
            return knots, coeffs, float(error)
        pieces *= 2
    raise HdfrmsError(f"{where}: the joint reference cannot follow the tip path within "
                      f"{TIP_TOLERANCE_M:g} m (a point near a singularity?)")


def tip_path(preset: Preset, start_m, moves, branch: str, start_s: float = 0.0,
             sample_s: float = 0.01, description: str = "") -> PiecewiseReference:
    """The joint reference of tip ``moves`` (:class:`Move`, targets in m) from the tip point
    ``start_m`` on ``branch``; see the module docstring."""
    if not moves:
        raise HdfrmsError("a tip path needs at least one move")
    here = np.asarray(start_m, float)
    theta0 = kinematics.inverse_kinematics(preset, here, branch, "the path's start")[0]
    pieces, durations, spans, worst = [], [], [], 0.0
    t = 0.0
    if start_s > 0:
        pieces.append(hold_piece(theta0, start_s))
        durations.append([start_s])
        t = start_s
    last = theta0
    for n, mv in enumerate(moves):
        path, _ = _segment(here, mv)
        knots, coeffs, error = tip_segment_joints(preset, path, mv.duration_s, sample_s,
                                                  branch, f"a point of move {n + 1}")
        if abs(coeffs[0, 0, 0] - last[0]) > math.pi:  # joint 1 keeps its turn count
            coeffs[0, :, 0] += 2 * math.pi * round((last[0] - coeffs[0, 0, 0]) / (2 * math.pi))
        worst = max(worst, error)
        pieces.append(coeffs)
        durations.append(np.diff(knots))
        spans.append((t, t + mv.duration_s))
        end = PiecewiseReference(knots, coeffs).at(knots[-1])[0]
        dwell = mv.dwell_s if mv.dwell_s > 0 else 1.0
        pieces.append(hold_piece(end, dwell))
        durations.append([dwell])
        t += mv.duration_s + dwell
        here, last = np.asarray(mv.target, float), end
    breaks, coeffs = concatenate(pieces, durations)
    return PiecewiseReference(breaks, coeffs, tuple(spans), "tip-path", description,
                              {"branch": branch, "fk_error_m": worst})


def sampled_table(times, angles, smoothing_lam: float | None = None,
                  description: str = "") -> PiecewiseReference:
    """The quintic spline through samples ``angles`` (n, 3) rad at ``times`` (n,) s, at rest
    at both ends (see the module docstring)."""
    t = np.asarray(times, float)
    y = np.asarray(angles, float)
    if smoothing_lam is not None:
        y = np.stack([make_smoothing_spline(t, y[:, j], lam=smoothing_lam)(t)
                      for j in range(3)], -1)
    coeffs = rest_spline(t, y)
    spans = ((float(t[0]), float(t[-1])),)
    if t[0] > 0:  # at rest before the first sample
        coeffs = np.concatenate([hold_piece(y[0], t[0]), coeffs], axis=1)
        t = np.concatenate([[0.0], t])
    return PiecewiseReference(t, coeffs, spans, "csv", description,
                              {"smoothing_lam": smoothing_lam})
