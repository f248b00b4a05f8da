"""Metrics of a run over a reference's moves (``metrics.json``'s ``reference_moves``).

With e = theta - theta_d in the log (1 ms rows) and the reference's moves [t_a, t_b]:

- ``rmse_moves`` (3,) rad: RMS of e over the union of the moves' windows;
- ``max_error_moves`` (3,) rad: the largest |e| there;
- per stop (the end t_b of each move), ``residual_tip_m``: the amplitude (max - min) / 2 of
  the link-3 tip deflection (``tip_deflection``, m, its transverse deflection from the root
  section's line) over [t_b + 1 s, t_b + 1 s + :data:`VIBRATION_WINDOW_S`], cut at the next
  move's start (None where the rest is shorter than 1 s or the run ends first), and
  ``error_at_stop_rad`` (3,), |e| at t_b + 1 s.
"""

from __future__ import annotations

import numpy as np

AFTER_STOP_S = 1.0
VIBRATION_WINDOW_S = 0.5


def move_metrics(log, reference) -> dict | None:
    """The metrics of the module docstring; None for a reference without moves."""
    moves = tuple(getattr(reference, "moves", ()))
    if not moves:
        return None
    t = np.asarray(log["t"], float)
    e = np.asarray(log["theta"], float) - np.asarray(log["theta_ref"], float)
    w = np.asarray(log["tip_deflection"], float)
    inside = np.zeros(len(t), bool)
    for a, b in moves:
        inside |= (t >= a - 1e-9) & (t <= b + 1e-9)
    out = {"moves_s": [[float(a), float(b)] for a, b in moves]}
    if np.any(inside):
        out["rmse_moves"] = np.sqrt(np.mean(e[inside] ** 2, axis=0)).tolist()
        out["max_error_moves"] = np.max(np.abs(e[inside]), axis=0).tolist()
    stops = []
    starts = [a for a, _ in moves]
    for _, b in moves:
        later = [a for a in starts if a > b + 1e-9]
        lo = b + AFTER_STOP_S
        hi = min([lo + VIBRATION_WINDOW_S] + later)
        window = (t >= lo - 1e-9) & (t <= hi + 1e-9)
        if hi <= lo or np.count_nonzero(window) < 2:
            stops.append({"stop_s": float(b), "residual_tip_m": None,
                          "error_at_stop_rad": None})
            continue
        k = int(np.argmax(window))
        stops.append({"stop_s": float(b),
                      "residual_tip_m": float((w[window].max() - w[window].min()) / 2),
                      "error_at_stop_rad": np.abs(e[k]).tolist()})
    out["stops"] = stops
    return out
