"""The assumed-mode model as a closed-loop plant: the comparison the paper's own simulation
makes, in the same loop, with the same controller and the same measurements.

State [x (5), x_dot (5), F (3)]: the 5-DOF AMM (:class:`~hdfrms_mj.design.amm.AssumedModeModel`,
with structural damping) driven by the paper-fidelity actuator forces (paper eqs. 11-15 in
force form, the equations of :func:`~hdfrms_mj.design.amm.simulate_hydraulic`), advanced at
the loop's 0.1 ms with the valve currents held over the step, as the MuJoCo plant holds them.
The step is linearly implicit (:meth:`AmmPlant._increments`): the motor's oil column reaches
10 kHz where the arm points up (its yaw inertia is smallest, docs/timescales.md), omega dt = 6,
beyond any explicit method at this step (RK4 diverged at 2 s); and it must be damped, not
kept: a trapezoidal step keeps it undamped near the Nyquist frequency of the 10 kHz controller,
whose servo then drives it (that run diverged at 1.99 s too). So the hydraulic couplings are
backward Euler, as in the MuJoCo plant step (``hydraulics_paper``), and the bending terms
trapezoidal (resolved: 187 Hz at most); M, b, g are frozen over a step. One evaluation of the
AMM a step.

What the controller sees is built as on the MuJoCo plant: encoders, the actuator forces, and
"strain gauges", the N hinge angles a chain of ``segments`` pieces shows for the AMM's
deflection (:meth:`~hdfrms_mj.design.modal.ModalEstimator.hinge_angles`). The same hinge angles
fill the logged ``qpos`` of the MuJoCo arm, so ``hdfrms render`` and ``hdfrms view`` replay
an AMM run with the arm's own model.

The object offers the interface of :class:`~hdfrms_mj.plant.plant.Plant` that
:class:`~hdfrms_mj.runs.closed_loop.ClosedLoop`'s general path uses (``reset``, ``step``,
``update_payload``, ``views(0)`` with ``theta``, ``theta_dot``, ``force``, ``datas[0]``, and
the readings ``load_pressure``, ``actuator_force``, ``chamber_pressure``, ``relief_flow``,
``payload_mass``, ``theta``, ``theta_dot``, ``hinge_angles``); the fused fast path is
MuJoCo's only.
A payload change is applied to the payload's point mass; the mode shapes stay those of the
initial payload (a model a designer would have).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from hdfrms_mj.design.actuator_model import actuator_model, moment_arms, piston_area
from hdfrms_mj.design.amm import AssumedModeModel, holding_currents
from hdfrms_mj.design.modal import ModalEstimator
from hdfrms_mj.errors import DivergenceError
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.hydraulics_paper import force_law
from hdfrms_mj.plant.model import TIMESTEP_S, build
from hdfrms_mj.plant.payload import PayloadSchedule

JOINT_RATE_LIMIT = 50.0  # rad/s: far beyond anything the arm does; past it the run diverged


class _Payload:
    """The payload schedule applied to the AMM's payload point mass."""

    def __init__(self, amm: AssumedModeModel, schedule: PayloadSchedule):
        self.amm, self.schedule = amm, schedule
        self.mass_kg = schedule.mass_at(0.0)

    def update(self, t: float) -> float:
        mass = self.schedule.mass_at(t)
        if mass != self.mass_kg:
            self.mass_kg = mass
            self.amm.set_payload_mass(mass)
        return mass


class AmmPlant:
    """One AMM simulation stepped by the closed loop (batch 1, paper fidelity)."""

    fidelity = "paper"
    batch = 1

    def __init__(self, preset: Preset, segments: int, payload: PayloadSchedule,
                 basis: str = "clamped_loaded"):
        self.preset = preset
        self.arm = build(preset, segments, payload.mass_at(0.0))  # indices, xml, nq
        self.amm = AssumedModeModel(preset, payload.mass_at(0.0), basis=basis, damping=True)
        self.payloads = [_Payload(self.amm, payload)]
        self.gauges = ModalEstimator(self.amm.basis, preset.mechanism.link3_length_m,
                                     segments)
        self.actuators = actuator_model(preset)
        self.dt = TIMESTEP_S
        self.steps = 0
        self.y = np.zeros(13)
        self._current = np.zeros(3)
        nq = self.arm.model.nq
        self.datas = [SimpleNamespace(qpos=np.zeros(nq), qvel=np.zeros(self.arm.model.nv),
                                      qfrc_applied=np.zeros(self.arm.model.nv), time=0.0)]
        self._views = SimpleNamespace(theta=np.zeros((1, 3)), theta_dot=np.zeros((1, 3)),
                                      force=np.zeros((1, 3)), pressure=np.zeros((1, 3, 2)),
                                      relief_flow=np.zeros((1, 3, 2)))
        self._lp = np.zeros((1, 3))

    # -- dynamics ---------------------------------------------------------------------------

    def _increments(self, current, tau_extra):
        """(dx_dot, dF) over one step h, linearly implicit: M, b, g, J and A_p frozen at the
        start of the step; the hydraulic couplings (the oil column through A_p^2 J, the
        leakage K_c + C_tm, the force in the joint) at the end of the step (backward Euler,
        as the MuJoCo plant step does, hydraulics_paper.py), the bending stiffness and damping at
        its midpoint (trapezoidal)."""
        x, v, force = self.y[:5], self.y[5:10], self.y[10:13]
        h, amm, act = self.dt, self.amm, self.actuators
        M, bias, grav = amm.dynamics(x, v)
        J = moment_arms(self.actuators, x[:3])
        ap = piston_area(act, current)
        # the paper-fidelity law over the step: h dF/dt at its start and its coefficients
        rate, (_, leak, velocity) = force_law(h * act.stiffness, ap, act.flow_gain,
                                              act.leakage, current, force, J, v[:3])
        K, D = amm.K, amm.D
        lhs = np.zeros((8, 8))
        rhs = np.zeros(8)
        # M dv = h [J (F + dF) + tau - b - g - K (q + h/4 (2 q_dot + dq_dot)) - D (...)]
        lhs[:5, :5] = M
        lhs[3:5, 3:5] += 0.25 * h * h * K + 0.5 * h * D
        lhs[:3, 5:8] = -h * np.diag(J)
        rhs[:5] = -bias - grav
        rhs[:3] += J * force + tau_extra
        rhs[3:5] -= K @ (x[3:5] + 0.5 * h * v[3:5]) + D @ v[3:5]
        rhs[:5] *= h
        # dF = h c [A_p K_q K_i I - K_ct (F + dF) - A_p^2 J (theta_dot + dtheta_dot)]
        lhs[5:8, 5:8] = np.diag(1.0 + leak)
        lhs[5:8, :3] = np.diag(velocity)
        rhs[5:8] = rate
        d = np.linalg.solve(lhs, rhs)
        return d[:5], d[5:8]

    def reset(self, theta) -> np.ndarray:
        """At rest at joint angles ``theta`` with the link's static deflection and the forces
        that hold the pose (H7). Returns the holding currents (1, 3)."""
        x = np.zeros(5)
        x[:3] = theta
        for _ in range(50):  # K q = -dV_g/dq, the gravity term depending weakly on q
            q = np.linalg.solve(self.amm.K, -self.amm.gravity(x)[3:])
            if np.allclose(q, x[3:], rtol=0, atol=1e-13):
                break
            x[3:] = q
        J = moment_arms(self.actuators, x[:3])
        self.y[:] = 0.0
        self.y[:5] = x
        self.y[10:13] = self.amm.gravity(x)[:3] / J
        self.payloads[0].update(0.0)
        self.steps = 0
        self._current = holding_currents(self.amm, self.preset, x)
        self._publish(0.0)
        return self._current[None, :].copy()

    def step(self, current) -> None:
        """One 0.1 ms step, the currents (1, 3) held, psi from ``qfrc_applied``."""
        data = self.datas[0]
        t = data.time
        self.update_payload()
        cur = self._current = np.asarray(current, float).reshape(3).copy()
        tau = data.qfrc_applied[self.arm.joint_dof]
        dv, dforce = self._increments(cur, tau)
        y, h = self.y, self.dt
        y[:5] += h * (y[5:10] + 0.5 * dv)
        y[5:10] += dv
        y[10:13] += dforce
        self.steps += 1
        self._publish(t + h)
        if not np.all(np.isfinite(self.y)) or np.any(np.abs(self.y[5:8]) > JOINT_RATE_LIMIT):
            worst = int(np.argmax(np.abs(np.nan_to_num(self.y[5:8], nan=np.inf))))
            y = self.y
            raise DivergenceError(f"the AMM plant diverged at t = {t + h:.4f} s (step "
                                  f"{self.steps}): joint {worst + 1} rate "
                                  f"{y[5 + worst]:.3g} rad/s", time_s=t + h, step=self.steps,
                                  where=f"joint {worst + 1}",
                                  state={"theta": y[:3], "theta_dot": y[5:8],
                                         "current": cur, "force": y[10:13]})

    def _publish(self, t: float) -> None:
        """The sensors' view of the state, in the arrays the loop reads."""
        x, xd, force = self.y[:5], self.y[5:10], self.y[10:13]
        p, data, arm = self._views, self.datas[0], self.arm
        p.theta[0], p.theta_dot[0], p.force[0] = x[:3], xd[:3], force
        # P_L = F / A_p, A_p by the current's sign (as the MuJoCo plant)
        self._lp[0] = force / piston_area(self.actuators, self._current)
        data.time = t
        data.qpos[arm.joint_qpos] = x[:3]
        data.qpos[arm.hinge_qpos] = self.gauges.hinge_angles(x[3:])
        data.qvel[arm.joint_dof] = xd[:3]
        data.qvel[arm.hinge_dof] = self.gauges.hinge_angles(xd[3:])

    # -- the Plant's interface ----------------------------------------------------------------

    def update_payload(self) -> np.ndarray:
        """Apply the payload schedule at t_n = n dt, n = round(time / dt) (as the MuJoCo
        plant); the mass (1,) in kg."""
        n = round(self.datas[0].time / self.dt)
        return np.array([self.payloads[0].update(n * self.dt)])

    def views(self, b: int = 0):
        """The state's arrays by the MuJoCo plant's names (theta, theta_dot, force (1, 3))."""
        del b  # one simulation
        return self._views

    def load_pressure(self) -> np.ndarray:
        """P_L = F / A_p (1, 3) in Pa."""
        return self._lp.copy()

    def actuator_force(self) -> np.ndarray:
        return self._views.force.copy()

    def chamber_pressure(self) -> np.ndarray:
        return self._views.pressure.copy()  # paper fidelity: none

    def relief_flow(self) -> np.ndarray:
        return self._views.relief_flow.copy()

    def payload_mass(self) -> np.ndarray:
        return np.array([self.payloads[0].mass_kg])

    def theta(self) -> np.ndarray:
        return self._views.theta.copy()

    def theta_dot(self) -> np.ndarray:
        return self._views.theta_dot.copy()

    def hinge_angles(self) -> np.ndarray:
        return self.datas[0].qpos[self.arm.hinge_qpos][None, :]

    @property
    def modal(self) -> np.ndarray:
        """The AMM's own modal coordinates q (2,)."""
        return self.y[3:5].copy()
