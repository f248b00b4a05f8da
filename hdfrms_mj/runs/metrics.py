"""Tracking metrics of a run (hazard H11: the definitions, written out).

With e_j(t) = theta_j(t) - theta_d,j(t) sampled every 1 ms over a window [t0, T]:

- RMSE_j = sqrt(mean e_j^2)                    (rad)
- ISE_j  = integral of e_j^2 dt                (rad^2 s), trapezoidal rule
- IAE_j  = integral of |e_j| dt                (rad s)
- settling_time_s_j: the first time after which |e_j| stays below 0.01 rad to the end
  of the run (the run's duration if it never does)

over the whole run (``rmse``, ``ise``, ``iae``) and from 3 s on (``*_steady``). The paper's
Table 4 values (RMSE ~1e-3, ISE ~5e-4, IAE ~3e-3) cannot all hold for one error signal over
10 s that starts at 0.25 and 0.3 rad; both windows are reported so either reading can be
compared. ``max_tip_deflection_m``: the largest |w(L3)| of the logged ``tip_deflection``
(the chain's own tip, from its hinge angles: :func:`link3_tip_deflection`);
``current_rms_a``: RMS valve current. Physical fidelity adds ``pressure_limited_fraction``
(rows where a relief or make-up valve passed flow) and ``clipped_fraction`` (the steps whose
current the valve clipped to its rating).
"""

from __future__ import annotations

import numpy as np

from hdfrms_mj.plant.layout import link3_layout

STEADY_FROM_S = 3.0
SETTLE_BAND_RAD = 0.01

# Table 4 of the paper, "with uncertainties": per joint 1, 2, 3, columns
# no payload, half, full, gradual, sudden 2 s, sudden 6 s
PAPER_TABLE4 = {
    "rmse": [[1.29e-3, 1.16e-3, 0.97e-3, 1.03e-3, 1.12e-3, 1.12e-3],
             [1.76e-3, 1.63e-3, 1.34e-3, 1.39e-3, 1.61e-3, 1.59e-3],
             [2.24e-3, 2.07e-3, 1.79e-3, 1.92e-3, 2.03e-3, 2.01e-3]],
    "ise": [[5.43e-4, 5.18e-4, 4.91e-4, 4.99e-4, 5.05e-4, 5.05e-4],
            [5.88e-4, 5.50e-4, 5.37e-4, 5.43e-4, 5.50e-4, 5.50e-4],
            [6.96e-4, 6.74e-4, 6.44e-4, 6.62e-4, 6.69e-4, 6.67e-4]],
    "iae": [[3.15e-3, 2.85e-3, 2.74e-3, 2.59e-3, 2.77e-3, 2.77e-3],
            [3.87e-3, 3.16e-3, 3.39e-3, 3.24e-3, 3.52e-3, 3.51e-3],
            [4.02e-3, 3.66e-3, 3.93e-3, 3.69e-3, 3.80e-3, 3.80e-3]],
}
TABLE4_CASES = ("uncertain-0kg", "uncertain-300kg", "uncertain-600kg", "payload-ramp",
                "payload-drop-2s", "payload-drop-6s")


def _window(t, e, t0):
    mask = t >= t0 - 1e-9
    return t[mask], e[mask]


def tracking_metrics(t, theta, theta_ref) -> dict:
    e = np.asarray(theta) - np.asarray(theta_ref)
    t = np.asarray(t)
    out = {}
    for suffix, t0 in (("", 0.0), ("_steady", STEADY_FROM_S)):
        tw, ew = _window(t, e, t0)
        if len(tw) < 2:  # a run shorter than the window: no value (JSON null)
            for key in ("rmse", "ise", "iae"):
                out[key + suffix] = [None] * e.shape[1]
            continue
        out["rmse" + suffix] = np.sqrt(np.mean(ew**2, axis=0)).tolist()
        out["ise" + suffix] = np.trapezoid(ew**2, tw, axis=0).tolist()
        out["iae" + suffix] = np.trapezoid(np.abs(ew), tw, axis=0).tolist()
    settle = []
    for j in range(e.shape[1]):
        outside = np.nonzero(np.abs(e[:, j]) >= SETTLE_BAND_RAD)[0]
        settle.append(float(t[outside[-1] + 1]) if len(outside) and outside[-1] + 1 < len(t)
                      else (float(t[-1]) if len(outside) else 0.0))
    out["settling_time_s"] = settle
    return out


def link3_tip_deflection(hinge_angles, length_m: float) -> np.ndarray:
    """Transverse deflection (m) of the link-3 tip from the straight line of its root section.

    The chain of :func:`~hdfrms_mj.plant.layout.link3_layout`: hinge i at x_i = (i + 1/2) l,
    l = L3 / N, the piece after it of length s_i = x_{i+1} - x_i (s_{N-1} = L3 - x_{N-1}),
    turned by the cumulative angle phi_i = a_0 + ... + a_i of the hinge angles a (rad), so
    w(L3) = sum_i s_i sin(phi_i). ``hinge_angles`` (..., N) gives (...) metres, positive
    toward +x of the root section's frame (the direction a positive hinge angle turns it).
    """
    a = np.asarray(hinge_angles, float)
    _, bounds = link3_layout(length_m, a.shape[-1])
    return np.sin(np.cumsum(a, axis=-1)) @ (bounds[2:] - bounds[1:-1])


def run_metrics(log) -> dict:
    m = tracking_metrics(log["t"], log["theta"], log["theta_ref"])
    w = np.asarray(log["tip_deflection"])
    m["max_tip_deflection_m"] = float(np.max(np.abs(w))) if len(w) else 0.0
    m["current_rms_a"] = np.sqrt(np.mean(np.asarray(log["current"]) ** 2, axis=0)).tolist()
    m["peak_load_pressure_pa"] = np.max(np.abs(log["load_pressure"]), axis=0).tolist()
    m["peak_current_a"] = np.max(np.abs(log["current"]), axis=0).tolist()
    if "pressure_limited" in log:
        m["pressure_limited_fraction"] = np.mean(log["pressure_limited"], axis=0).tolist()
    if "valve_clipped" in log:  # rows after the first: each covers the steps since the last
        clipped = np.asarray(log["valve_clipped"])[1:]
        m["clipped_fraction"] = (np.mean(clipped, axis=0).tolist() if len(clipped)
                                 else [0.0] * 3)
    return m


def high_frequency_current(log, window_s: float = 0.02) -> list[float]:
    """RMS of the current minus its moving average over ``window_s`` (A, per joint): the
    measure of chattering used to compare sat against sgn."""
    current = np.asarray(log["current"])
    k = max(2, int(round(window_s / 1e-3)))
    kernel = np.ones(k) / k
    smooth = np.stack([np.convolve(current[:, j], kernel, mode="same") for j in range(3)], 1)
    return np.sqrt(np.mean((current - smooth)[k:-k] ** 2, axis=0)).tolist()
