"""Cross-validation of link 3: MuJoCo chain against the assumed-mode model and exact theory.

Frequencies: for N in (5, 10, 20), payload 0 / 300 / 600 kg as a point mass, theta3 free
("pinned") and locked ("clamped"): the chain's first two bending frequencies (MuJoCo's M and
K, :mod:`hdfrms_mj.plant.linear`), the AMM's with the paper's modes (``amm_hz``) and with the
payload-aware exact modes of the same boundary (``amm_loaded_hz``), and the exact frequency
equation (``exact_hz``).

Time responses (gravity off, joints held by a 1e12 kg m^2 armature where locked):

- ``free``: theta1..3 locked, link 3 released from its first clamped mode shape (1 cm at the
  tip); tip deflection of the chain against the AMM with the clamped basis.
- ``forced``: theta1, theta2 locked, a torque pulse on theta3 (sin^2, 0.2 s); theta3 and the
  tip's transverse position of the chain against the AMM with the clamped basis (consistent)
  and with the paper's basis and forcing (hazard H1b: its joint torque barely reaches the
  modes, and its theta3 is a chord angle).

The chain carries the ``discrete`` integrator's numerical damping (about omega h / 2, 0.24 %
on mode 1 at h = 0.1 ms, against the structural 1 %), so the free response is also run at
h = 25 us, where it is 0.06 %.
"""

from __future__ import annotations

import copy
import math
import time

import mujoco
import numpy as np
from scipy.integrate import solve_ivp

from hdfrms_mj.design.amm import AssumedModeModel
from hdfrms_mj.design.beam import BOUNDARIES, CLAMPED, Beam
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.linear import link3_frequencies_hz
from hdfrms_mj.plant.model import build, link3_layout

SEGMENTS = (5, 10, 20)
PAYLOADS = (0.0, 300.0, 600.0)
LOCK_ARMATURE = 1e12
PULSE_NM = 2000.0
PULSE_S = 0.2


def frequency_records(preset: Preset, segments=SEGMENTS, payloads=PAYLOADS) -> list[dict]:
    m = preset.mechanism
    out = []
    for payload in payloads:
        beam = Beam(m.link3_length_m, m.link3_density_kg_m, m.link3_bending_stiffness_nm2,
                    payload)
        paper = AssumedModeModel(preset, payload, "paper")
        for boundary in BOUNDARIES:
            locked = boundary == CLAMPED
            exact = beam.frequencies_hz(boundary)
            amm = paper.linear_frequencies_hz(locked)
            loaded_name = "clamped_loaded" if locked else "pinned_loaded"
            loaded = AssumedModeModel(preset, payload, loaded_name).linear_frequencies_hz(locked)
            for n in segments:
                chain = link3_frequencies_hz(build(preset, n, payload), boundary)
                for mode in (1, 2):
                    out.append({
                        "boundary": boundary, "payload_kg": payload, "segments": n,
                        "mode": mode, "mujoco_hz": float(chain[mode - 1]),
                        "amm_hz": float(amm[mode - 1]),
                        "amm_loaded_hz": float(loaded[mode - 1]),
                        "exact_hz": float(exact[mode - 1]),
                    })
    return out


def _locked_chain(preset, payload, segments, lock, timestep):
    arm = build(preset, segments, payload)
    model = copy.deepcopy(arm.model)
    model.opt.gravity[:] = 0.0
    model.opt.timestep = timestep
    for k in lock:
        model.dof_armature[arm.joint_dof[k]] = LOCK_ARMATURE
    return arm, model


def _dominant_frequency(t, signal) -> float:
    """Mean frequency from upward zero crossings (linear interpolation), in Hz."""
    s = signal - np.mean(signal)
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    return float(1.0 / np.mean(np.diff(tc)))


def _peak_envelope(signal, t, window) -> float:
    return float(np.max(np.abs(signal[t <= window])))


def free_response(preset: Preset, payload: float, segments: int = 20,
                  timestep: float = 1e-4, duration: float = 2.0, tip_m: float = 0.01) -> dict:
    amm = AssumedModeModel(preset, payload, "clamped_loaded", damping=True)
    q0 = np.array([tip_m, 0.0])  # the clamped basis has unit tip deflection
    arm, model = _locked_chain(preset, payload, segments, (0, 1, 2), timestep)
    data = mujoco.MjData(model)
    # each piece takes the mode's slope at its midpoint; the root piece is clamped (slope 0)
    _, bounds = link3_layout(preset.mechanism.link3_length_m, segments)
    slopes = q0 @ amm.basis.shape(0.5 * (bounds[1:] + bounds[:-1]), 1)
    slopes[0] = 0.0
    data.qpos[arm.hinge_qpos] = np.diff(slopes)
    mujoco.mj_forward(model, data)
    steps = int(round(duration / timestep))
    every = max(1, int(round(1e-3 / timestep)))
    t_mj, tip_mj = [], []
    for n in range(steps + 1):
        if n % every == 0:
            mujoco.mj_kinematics(model, data)  # site_xpos of the current qpos
            t_mj.append(data.time)
            tip_mj.append(data.site_xpos[arm.tip_site][0])
        mujoco.mj_step(model, data)
    t_mj, tip_mj = np.array(t_mj), np.array(tip_mj)
    amm.g = 0.0
    x0 = np.zeros(10)
    x0[3:5] = q0
    sol = _simulate_held(amm, duration, t_mj, held=(0, 1, 2), y0=x0, pulse=False)
    tip_amm = np.array([amm.tip_deflection(q) for q in sol.y[3:5].T])
    diff = tip_mj - tip_amm
    return {
        "kind": "free", "payload_kg": payload, "segments": segments, "timestep_s": timestep,
        "signal": "tip deflection (m)",
        "mujoco_hz": _dominant_frequency(t_mj, tip_mj),
        "amm_hz": _dominant_frequency(t_mj, tip_amm),
        "amplitude_ratio_0_5s": _peak_envelope(tip_mj[t_mj > 0.25], t_mj[t_mj > 0.25], 0.5)
        / _peak_envelope(tip_amm[t_mj > 0.25], t_mj[t_mj > 0.25], 0.5),
        "rms_difference": float(np.sqrt(np.mean(diff**2))),
        "peak_difference": float(np.max(np.abs(diff))),
        "peak_signal": float(np.max(np.abs(tip_amm))),
        "series": {"t": t_mj, "mujoco": tip_mj, "amm": tip_amm},
    }


def _pulse(t):
    return PULSE_NM * math.sin(math.pi * t / PULSE_S) ** 2 if t < PULSE_S else 0.0


def forced_response(preset: Preset, payload: float, segments: int = 20,
                    duration: float = 1.5) -> dict:
    """theta3 torque pulse, theta1-2 locked: chain against both AMM bases."""
    arm, model = _locked_chain(preset, payload, segments, (0, 1), 1e-4)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    dof3 = arm.joint_dof[2]
    t_mj, th_mj, tip_mj = [], [], []
    for n in range(int(round(duration / 1e-4)) + 1):
        if n % 10 == 0:
            mujoco.mj_kinematics(model, data)
            t_mj.append(data.time)
            th_mj.append(data.qpos[arm.joint_qpos[2]])
            tip_mj.append(data.site_xpos[arm.tip_site][0])
        data.qfrc_applied[dof3] = _pulse(data.time)
        mujoco.mj_step(model, data)
    t_mj = np.array(t_mj)
    out = {"kind": "forced", "payload_kg": payload, "segments": segments,
           "signal": "theta3 (rad) and tip transverse position (m)",
           "series": {"t": t_mj, "mujoco_theta3": np.array(th_mj),
                      "mujoco_tip": np.array(tip_mj)}}
    L3 = preset.mechanism.link3_length_m
    for name in ("clamped_loaded", "paper"):
        amm = AssumedModeModel(preset, payload, name, damping=True)
        amm.g = 0.0  # gravity off, as in the chain
        sol = _simulate_held(amm, duration, t_mj, held=(0, 1))
        th = sol.y[2]
        tip = np.array([L3 * math.sin(a) + amm.tip_deflection(q) * math.cos(a)
                        for a, q in zip(th, sol.y[3:5].T, strict=True)])
        out["series"][f"{name}_theta3"] = th
        out["series"][f"{name}_tip"] = tip
        d_th = out["series"]["mujoco_theta3"] - th
        d_tip = out["series"]["mujoco_tip"] - tip
        out[name] = {
            "theta3_rms_difference_rad": float(np.sqrt(np.mean(d_th**2))),
            "theta3_peak_difference_rad": float(np.max(np.abs(d_th))),
            "tip_rms_difference_m": float(np.sqrt(np.mean(d_tip**2))),
            "tip_peak_difference_m": float(np.max(np.abs(d_tip))),
            "peak_tip_m": float(np.max(np.abs(tip))),
        }
    out["mujoco_peak_tip_m"] = float(np.max(np.abs(out["series"]["mujoco_tip"])))
    return out


def _simulate_held(amm: AssumedModeModel, duration, t_eval, held, y0=None, pulse=True):
    """The AMM with the joints in ``held`` locked, optionally under the theta3 torque pulse."""
    free = [k for k in range(5) if k not in held]

    def rhs(t, y):
        x, xd = y[:5], y[5:]
        tau3 = _pulse(t) if pulse else 0.0
        mass, bias, gravity = amm.dynamics(x, xd)  # one pass over the mass points
        force = amm.B @ np.array([0.0, 0.0, tau3]) - bias - gravity
        force[3:] -= amm.K @ x[3:] + amm.D @ xd[3:]
        acc = np.zeros(5)
        acc[free] = np.linalg.solve(mass[np.ix_(free, free)], force[free])
        return np.concatenate([xd, acc])

    y0 = np.zeros(10) if y0 is None else y0
    return solve_ivp(rhs, (0.0, duration), y0, method="DOP853", t_eval=t_eval,
                     rtol=1e-8, atol=1e-12, max_step=PULSE_S / 20)


def run(preset: Preset, report_dir=None, progress=None) -> dict:
    """All records; with ``report_dir`` also plots and a Markdown summary."""
    started = time.perf_counter()
    freqs = frequency_records(preset)
    if progress:
        progress("frequencies done")
    responses = []
    for payload in (0.0, 600.0):
        responses.append(free_response(preset, payload, 20, 1e-4))
        responses.append(free_response(preset, payload, 20, 2.5e-5))
        responses.append(forced_response(preset, payload, 20))
        if progress:
            progress(f"time responses at {payload:g} kg done")
    result = {"preset": preset.name, "frequencies": freqs,
              "responses": [{k: v for k, v in r.items() if k != "series"} for r in responses],
              "wall_time_s": time.perf_counter() - started}
    if report_dir is not None:
        from hdfrms_mj.outputs.validation_report import write_report

        write_report(report_dir, result, responses)
    return result
