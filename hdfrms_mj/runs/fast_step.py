"""Fused compiled steps for the common case: the composite controller (or its ASMC
comparator) on one MuJoCo plant, in paper or physical fidelity, without sensor noise.

Each 0.1 ms step, in compiled code: the plant's load-pressure reading
(:func:`hdfrms_mj.plant.compiled.load_pressure`); in physical fidelity the actuator forces
A1 p1 - A2 p2 from the chamber pressures (:func:`chamber_force`, what the general path's
``PlantStep.actuator_force`` gives); the controller's compiled step (from its
``compiled()``: :mod:`controllers.compiled`, which reads the chamber pressures in physical
fidelity); the uncertainty's current offset; the log row (in physical fidelity with the
chamber pressures and the relief flags); and the plant's compiled step
(:func:`hdfrms_mj.plant.compiled.plant_step`: predict, write, MuJoCo's mj_step, commit,
check) on the plant's state record (a :class:`~hdfrms_mj.plant.compiled.PlantState`).
:func:`run_steps` loops over them without leaving compiled code; ClosedLoop._run_fused hands
control back to Python every 50 steps and wherever the payload changes. Same arithmetic as
the general path (the same controller step, the same plant step, the same products and
differences for the forces), so logs are identical; it only saves the Python between them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdfrms_mj.plant import compiled
from hdfrms_mj.runs.closed_loop import uncertainty_terms

DONE = -1  # run_steps reached the last step (after its log row)
# the log's per-row series run_steps writes, in the order of its ``logs`` (the last two in
# physical fidelity only); a run whose log has another (but the controller's own, its
# extra_log, and those computed after the loop) takes the general path
LOG_KEYS = ("t", "theta", "q", "load_pressure", "current", "current_parts", "critic_weights",
            "payload", "qpos", "chamber_pressure", "pressure_limited", "spool_current",
            "valve_clipped")


@njit(cache=True)
def chamber_force(plant, out):
    """F = A1 p1 - A2 p2 (n,) in N (N m for the motor) from the chamber pressures (Pa): the
    physical plant's actuator force, as its pressure transducers give it."""
    act, pressure = plant.act, plant.pressure
    for j in range(out.shape[0]):
        out[j] = act.area1[j] * pressure[0, j, 0] - act.area2[j] * pressure[0, j, 1]


@njit(cache=True)
def pre(t, first, plant, ctl_step, ctl_state, sensors, offset, current, load_pressure):
    """The readings at t, the controller and the step's valve currents (3,) into current."""
    force_meas, hinge, hinge_rate, _, pressure = sensors
    # the load-pressure reading of the state at t (before this step's current is applied)
    compiled.load_pressure(plant, load_pressure)
    if plant.physical:  # (in paper fidelity force_meas is the plant's own force array)
        chamber_force(plant, force_meas)
    ctl_step(t, first, plant.theta[0], plant.theta_dot[0], force_meas, hinge, hinge_rate,
             pressure, ctl_state)
    ctl_current = ctl_state.current
    for j in range(current.shape[0]):
        current[j] = ctl_current[j] + offset[j]


@njit(cache=True)
def _uncertainty(t, d, unc, psi, force):
    """The uncertainty's draw d (precomputed) at t: the current offset and the joint
    torque psi written into qfrc_applied."""
    scale, _, draws, c_nominal, offset, qfrc_applied, joint_dof = unc
    uncertainty_terms(t, draws[d], scale, psi, force)
    for j in range(3):
        offset[j] = force[j] / c_nominal[j]
        qfrc_applied[joint_dof[j]] = psi[j]


@njit(cache=True)
def _log_physical(row, plant, physical_logs, last_clipped, log_every):
    """The chamber pressures (Pa), whether a relief or anti-cavitation valve passed flow in
    the last step, the spool positions (A) and the fraction of the steps since the last row
    whose current the valve clipped, per actuator (the general path's ``chamber_pressure``,
    ``pressure_limited``, ``spool_current``, ``valve_clipped``); ``last_clipped``: the
    valves' running count of clipped steps at the last row."""
    chamber_log, limited_log, spool_log, clipped_log = physical_logs
    pressure, relief, spool, clipped = plant.pressure, plant.relief_flow, plant.spool, \
        plant.clipped
    for j in range(chamber_log.shape[1]):
        chamber_log[row, j, 0] = pressure[0, j, 0]
        chamber_log[row, j, 1] = pressure[0, j, 1]
        limited_log[row, j] = relief[0, j, 0] != 0.0 or relief[0, j, 1] != 0.0
        spool_log[row, j] = spool[0, j]
        clipped_log[row, j] = 0.0 if row == 0 else (clipped[0, j] - last_clipped[j]) / log_every
        last_clipped[j] = clipped[0, j]


@njit(cache=True)
def _log(row, t, plant, load_pressure, current, ctl_out, qpos, logs, payload_kg,
         last_clipped, log_every):
    t_log, th_log, q_log, lp_log, cur_log, parts_log, w_log, m_log, qpos_log = logs[:9]
    parts, modal, weights = ctl_out
    t_log[row] = t
    for j in range(3):
        th_log[row, j] = plant.theta[0, j]
        lp_log[row, j] = load_pressure[0, j]
        cur_log[row, j] = current[j]
        for i in range(3):
            parts_log[row, i, j] = parts[i, j]
    q_log[row, 0] = modal[0]
    q_log[row, 1] = modal[1]
    for i in range(weights.shape[0]):
        w_log[row, i] = weights[i]
    m_log[row] = payload_kg
    for i in range(qpos.shape[0]):
        qpos_log[row, i] = qpos[i]
    if plant.physical:
        _log_physical(row, plant, logs[9:], last_clipped, log_every)


@njit(cache=True)
def run_steps(n0, n1, last, dt, plant, sensors, ctl_step, ctl_state, ctl_out, unc, log_every,
              logs, row, payload_kg, load_pressure, current, last_clipped):
    """Steps n0 .. n1 - 1 of the fused loop without leaving compiled code.

    ``plant``: the plant's PlantState; ``sensors``: (actuator force, hinge angles, hinge
    rates, qpos, chamber pressures (3, 2)) views (the force: the plant's own array in paper
    fidelity, one :func:`chamber_force` fills in physical fidelity); ``ctl_step``,
    ``ctl_state``: the controller's compiled step and its state (``ctl.compiled()``), passed
    on their own (a tuple of arrays only is typed by numba's C fast path); ``ctl_out``: views
    of its (parts, modal estimate, critic weights) for the log; ``unc``: (scale, draw_row,
    draws, C~, offset, qfrc_applied, joint_dof), draws precomputed with ``draw_row[n]`` >= 0
    where one is due; ``logs``: the log's arrays of :data:`LOG_KEYS`, the last four (chamber
    pressures, relief flags, spool positions, clipped fractions) written in physical fidelity
    only; ``last_clipped`` (3,): the valves' running count of clipped steps at the last log
    row, kept by the caller across calls (read only after row 0 has set it). Per step: the
    draw, :func:`pre`, the log row every ``log_every`` steps, the plant step. Returns (next step,
    next log row, code): code 0 ran through, :data:`DONE` reached step ``last`` (after its
    log row), else the plant step's status (its step is the returned one minus 1).
    """
    psi = np.zeros(3)
    force = np.zeros(3)
    qpos = sensors[3]
    draw_row = unc[1]
    for n in range(n0, n1):
        t = n * dt
        d = draw_row[n]
        if d >= 0:
            _uncertainty(t, d, unc, psi, force)
        pre(t, n == 0, plant, ctl_step, ctl_state, sensors, unc[4], current, load_pressure)
        if n % log_every == 0:
            _log(row, t, plant, load_pressure, current, ctl_out, qpos, logs, payload_kg,
                 last_clipped, log_every)
            row += 1
        if n == last:
            return n + 1, row, DONE
        status = compiled.plant_step(plant, current)
        if status != compiled.OK:
            return n + 1, row, status
    return n1, row, 0
