"""Metrics of a run over a reference's moves (``metrics.json``'s ``reference_moves``).

With e = theta - theta_d in the log (1 ms rows) and the reference's moves [t_a, t_b]:

- ``rmse_moves`` (3,) rad: RMS of e over the union of the moves' windows;
- ``max_error_moves`` (3,) rad: the largest |e| there;
- per stop (the end t_b of each move), ``residual_tip_m``: the amplitude (max - min) / 2 of
  the link-3 tip deflection (``tip_deflection``, m, its transverse deflection from the root
  section's line; the static sag drops out) over the :data:`VIBRATION_WINDOW_S` that end
  1 s after the stop, [t_b + 0.5 s, t_b + 1 s] (None where the next move starts or the run
  ends before t_b + 1 s); ``tip_at_stop_m`` the same over [t_b, t_b + 0.5 s] (how much
  there was to damp); ``error_at_stop_rad`` (3,), |e| at t_b + 1 s.
"""

from __future__ import annotations

import numpy as np

AFTER_STOP_S = 1.0
VIBRATION_WINDOW_S = 0.5


def _amplitude(t, w, lo, hi) -> float:
    window = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    return float((w[window].max() - w[window].min()) / 2)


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
        later = min([a for a in starts if a > b + 1e-9] + [np.inf])
        hi = b + AFTER_STOP_S
        if hi > later + 1e-9 or hi > t[-1] + 1e-9:
            stops.append({"stop_s": float(b), "residual_tip_m": None, "tip_at_stop_m": None,
                          "error_at_stop_rad": None})
            continue
        stops.append({"stop_s": float(b),
                      "residual_tip_m": _amplitude(t, w, hi - VIBRATION_WINDOW_S, hi),
                      "tip_at_stop_m": _amplitude(t, w, b, b + VIBRATION_WINDOW_S),
                      "error_at_stop_rad": np.abs(e[int(np.argmin(np.abs(t - hi)))]).tolist()})
    out["stops"] = stops
    return out


def moves_text(moves: dict) -> str:
    """The lines ``hdfrms run`` prints for :func:`move_metrics`."""
    lines = []
    if "rmse_moves" in moves:
        lines.append("over the moves: rmse " + " / ".join(f"{v:.3e}" for v in
                                                         moves["rmse_moves"])
                     + " rad, max |e| " + " / ".join(f"{v:.3e}" for v in
                                                     moves["max_error_moves"]) + " rad")
    shown = [s for s in moves["stops"] if s["residual_tip_m"] is not None]
    if shown:
        lines.append(f"residual tip vibration {AFTER_STOP_S:g} s after each stop: "
                     + ", ".join(f"{s['residual_tip_m']:.2e} m (stop at {s['stop_s']:g} s, "
                                 f"{s['tip_at_stop_m']:.2e} m just after it)" for s in shown))
    return "\n".join(lines)
