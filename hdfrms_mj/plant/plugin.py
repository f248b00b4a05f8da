"""The hydraulic actuator plugin: advances the valve-cylinder states every MuJoCo step.

Per step of every simulation in a batch (state arrays have a leading batch axis B):

1. ``before_step`` reads theta and dtheta/dt of the three joints, runs the fidelity's
   ``predict`` kernel, and writes the affine end-of-step force F+ = F* - d ydot+ into MuJoCo:
   F* as the actuator's force (ctrl; MuJoCo multiplies by the tendon moment J) and J^2 d as
   the joint's damping, which the ``discrete`` integrator treats implicitly.
2. ``mj_step`` (the caller's).
3. ``after_step`` reads the new joint state and runs ``commit``: the exact implicit update of
   the hydraulic state for the motion MuJoCo produced.

The joints theta1..3 carry no other damping, so overwriting their ``dof_damping`` is safe;
each simulation in a batch has its own MjModel for this reason.

Readings a controller may use (what pressure transducers give): :attr:`load_pressure` (B, 3)
in both fidelities, :attr:`chamber_pressure` (B, 3, 2) in physical fidelity.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.plant import hydraulics_paper, hydraulics_physical
from hdfrms_mj.plant.actuators import (
    C_AREA1,
    C_AREA2,
    C_DIRECT,
    C_KCT,
    C_KI,
    C_KQKI,
    C_KV,
    C_LEAK,
    C_MOUNT_A,
    C_MOUNT_B,
    C_OFFSET,
    F_LAMINAR,
    F_LEAKAGE_ON,
    F_SUPPLY,
    F_TANK,
    ActuatorSet,
)
from hdfrms_mj.plant.geometry import cylinder_length, moment_arm

PAPER = "paper"
PHYSICAL = "physical"
MAX_PAPER_PRESSURE_PA = 1e10
FIDELITIES = (PAPER, PHYSICAL)


@njit(cache=True)
def _write_actuation(force, damping, arm, ctrl, dof_damping):
    """ctrl = F*, dof_damping = J^2 d (one simulation)."""
    for j in range(force.shape[1]):
        ctrl[j] = force[0, j]
        dof_damping[j] = arm[0, j] * arm[0, j] * damping[0, j]


@njit(cache=True)
def _applied_torque(force, damping, arm, theta_dot, out):
    """tau = J (F* - d J theta_dot+): the torque MuJoCo applied over the step."""
    for b in range(force.shape[0]):
        for j in range(force.shape[1]):
            out[b, j] = arm[b, j] * (force[b, j] - damping[b, j] * arm[b, j] * theta_dot[b, j])


class HydraulicPlugin:
    """Hydraulic state and its coupling to B MuJoCo simulations of the arm."""

    def __init__(self, actuators: ActuatorSet, fidelity: str, batch: int, timestep: float,
                 joint_qpos: np.ndarray, joint_dof: np.ndarray, names=None):
        if fidelity not in FIDELITIES:
            raise HdfrmsError(f"fidelity '{fidelity}' must be one of {', '.join(FIDELITIES)}")
        self.actuators = actuators
        self.fidelity = fidelity
        self.batch = batch
        self.h = float(timestep)
        n = actuators.coef.shape[0]
        self.n = n
        self.names = names or ["motor", "cylinder2", "cylinder3"][:n]
        q0, d0 = int(joint_qpos[0]), int(joint_dof[0])
        if list(joint_qpos) != list(range(q0, q0 + n)) or list(joint_dof) != list(
                range(d0, d0 + n)):
            raise ValueError("the actuated joints must have consecutive qpos and dof addresses")
        self._q = slice(q0, q0 + n)
        self._d = slice(d0, d0 + n)
        shape = (batch, n)
        self.current = np.zeros(shape)
        self.theta = np.zeros(shape)
        self.theta_dot = np.zeros(shape)
        self.force = np.zeros(shape)  # paper fidelity state: F = A_p P_L (N or N m)
        self.pressure = np.zeros((batch, n, 2))  # physical fidelity state (Pa)
        self.relief_flow = np.zeros((batch, n, 2))
        self.predicted_force = np.zeros(shape)
        self.damping = np.zeros(shape)
        self.arm = np.zeros(shape)
        self.length = np.zeros(shape)
        self.length_new = np.zeros(shape)
        self.torque = np.zeros(shape)  # joint torque applied over the last step (N m)
        self._lp = np.zeros(shape)
        self._checks = 0

    # ---- state ------------------------------------------------------------------------
    def set_equilibrium(self, torque: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Hydraulic state that gives ``torque`` (B, 3) at rest at ``theta``; returns the
        holding currents (B, 3). Physical fidelity: p1 + p2 = P_s + P_t (the symmetric
        valve at rest) and A1 p1 - A2 p2 = tau / J; the current makes up the leakage."""
        n = self.n
        torque = np.asarray(torque, float).reshape(self.batch, n)
        theta = np.asarray(theta, float).reshape(self.batch, n)
        coef, fluid = self.actuators.coef, self.actuators.fluid
        arm = np.ones((self.batch, n))
        for j in self._cylinders():
            c = coef[j]
            arm[:, j] = moment_arm(theta[:, j], c[C_MOUNT_A], c[C_MOUNT_B], c[C_OFFSET])
        if np.any(np.abs(arm) < 1e-9):
            raise HdfrmsError("the initial pose puts a cylinder at J = 0: no force can hold it")
        force = torque / arm
        current = np.zeros_like(force)
        if self.fidelity == PAPER:
            self.force[:] = force
            area = np.where(force >= 0, coef[:, C_AREA1], coef[:, C_AREA2])
            current[:] = coef[:, C_KCT] * force / (area * coef[:, C_KQKI])
        else:
            ps, pt = fluid[F_SUPPLY], fluid[F_TANK]
            a1, a2 = coef[:, C_AREA1], coef[:, C_AREA2]
            p1 = (force + a2 * (ps + pt)) / (a1 + a2)
            p2 = ps + pt - p1
            self.pressure[:, :, 0] = p1
            self.pressure[:, :, 1] = p2
            lk = coef[:, C_LEAK] * fluid[F_LEAKAGE_ON]
            plam = fluid[F_LAMINAR]
            dp = np.where(p1 >= p2, ps - p1, p1 - pt)
            root = dp / (dp * dp + plam * plam) ** 0.25
            with np.errstate(divide="ignore", invalid="ignore"):
                x = np.where(np.abs(root) > 0, lk * (p1 - p2) / (coef[:, C_KV] * root), 0.0)
            current[:] = x / coef[:, C_KI]
        self.theta[:] = theta
        self.current[:] = current
        self._update_lengths(theta)
        self.torque[:] = torque
        return current

    def holdable(self) -> np.ndarray:
        """(B, 3) bool: the equilibrium pressures lie between tank and supply (physical)."""
        if self.fidelity == PAPER:
            return np.ones((self.batch, self.n), bool)
        fluid = self.actuators.fluid
        p = self.pressure
        return np.all((p >= fluid[F_TANK] - 1e-6) & (p <= fluid[F_SUPPLY] + 1e-6), axis=2)

    def _cylinders(self):
        return [j for j in range(self.n) if self.actuators.coef[j, C_DIRECT] < 0.5]

    def _update_lengths(self, theta):
        coef = self.actuators.coef
        self.length[:] = theta
        for j in self._cylinders():
            c = coef[j]
            self.length[:, j] = cylinder_length(theta[:, j], c[C_MOUNT_A], c[C_MOUNT_B],
                                                c[C_OFFSET])

    # ---- the step -----------------------------------------------------------------------
    def bind(self, models, datas) -> None:
        """Work on MjData's own arrays (one simulation): theta and theta_dot become views of
        qpos and qvel, and the step writes ctrl and dof_damping without copies."""
        if self.batch != 1:
            return
        model, data = models[0], datas[0]
        self._bound = data
        self.theta = data.qpos[self._q].reshape(1, self.n)
        self.theta_dot = data.qvel[self._d].reshape(1, self.n)
        self._ctrl = data.ctrl
        self._dof_damping = model.dof_damping[self._d]

    _bound = None

    def before_step(self, models, datas, current: np.ndarray) -> None:
        """Compute this step's actuator forces and implicit damping and write them."""
        if self._bound is not datas[0]:
            self.bind(models, datas)
        if self.batch == 1:  # bound: theta and theta_dot are MjData's
            self.current[:] = current  # (3,) or (1, 3)
            self._predict()
            _write_actuation(self.predicted_force, self.damping, self.arm, self._ctrl,
                             self._dof_damping)
            return
        self.current[:] = current
        q, d = self._q, self._d
        for b in range(self.batch):
            self.theta[b] = datas[b].qpos[q]
            self.theta_dot[b] = datas[b].qvel[d]
        self._predict()
        for b in range(self.batch):
            datas[b].ctrl[:] = self.predicted_force[b]
            models[b].dof_damping[d] = self.arm[b] * self.arm[b] * self.damping[b]

    def _predict(self) -> None:
        coef = self.actuators.coef
        if self.fidelity == PAPER:
            hydraulics_paper.predict(self.force, self.theta, self.current, coef, self.h,
                                     self.predicted_force, self.damping, self.arm)
        else:
            hydraulics_physical.predict(self.pressure, self.theta, self.theta_dot, self.current,
                                        coef, self.actuators.fluid, self.h,
                                        self.predicted_force, self.damping, self.arm,
                                        self.length)

    def after_step(self, datas) -> None:
        """Advance the hydraulic state to the end of the step MuJoCo just took."""
        if self.batch != 1:
            q, d = self._q, self._d
            for b in range(self.batch):
                self.theta[b] = datas[b].qpos[q]
                self.theta_dot[b] = datas[b].qvel[d]
        _applied_torque(self.predicted_force, self.damping, self.arm, self.theta_dot,
                        self.torque)
        if self.fidelity == PAPER:
            hydraulics_paper.commit(self.predicted_force, self.damping, self.arm,
                                    self.theta_dot, self.force)
        else:
            hydraulics_physical.commit(self.pressure, self.length, self.theta, self.current,
                                       self.actuators.coef, self.actuators.fluid, self.h,
                                       self.relief_flow, self.length_new)
            self.length, self.length_new = self.length_new, self.length

    def check(self, time_s: float, full: bool = False) -> None:
        """Raise DivergenceError if the hydraulic state is not finite, or (paper fidelity,
        which has no pressure limit) if a load pressure exceeds 10 GPa, far outside any
        physical range."""
        state = self.force if self.fidelity == PAPER else self.pressure
        if not math.isfinite(float(state.sum())):
            bad = np.argwhere(~np.isfinite(state.reshape(self.batch, -1)))[0]
            raise DivergenceError(
                f"hydraulic state not finite at t = {time_s:.4f} s "
                f"(simulation {bad[0]}, actuator {self.names[bad[1] % self.n]})"
            )
        self._checks += 1
        if self.fidelity == PAPER and (full or self._checks % 50 == 0):
            lp = np.abs(self.load_pressure)
            if lp.max() > MAX_PAPER_PRESSURE_PA:
                b, j = np.unravel_index(int(np.argmax(lp)), lp.shape)
                raise DivergenceError(
                    f"load pressure {lp[b, j] / 1e6:.3g} MPa at t = {time_s:.4f} s "
                    f"(simulation {b}, actuator {self.names[j]}): outside any physical range")

    # ---- readings -------------------------------------------------------------------------
    @property
    def load_pressure(self) -> np.ndarray:
        """P_L (B, 3) in Pa: F / A_p in paper fidelity, p1 - p2 in physical fidelity (what a
        differential pressure transducer across the actuator reads)."""
        if self.fidelity == PAPER:
            hydraulics_paper.load_pressure(self.force, self.current, self.actuators.coef,
                                           self._lp)
        else:
            np.subtract(self.pressure[:, :, 0], self.pressure[:, :, 1], out=self._lp)
        return self._lp

    @property
    def chamber_pressure(self) -> np.ndarray:
        """(B, 3, 2) chamber pressures in Pa (physical fidelity; zeros in paper fidelity)."""
        return self.pressure

    @property
    def actuator_force(self) -> np.ndarray:
        """Hydraulic force (N, or N m for the motor) of the current state."""
        if self.fidelity == PAPER:
            return self.force
        coef = self.actuators.coef
        return coef[:, C_AREA1] * self.pressure[:, :, 0] - coef[:, C_AREA2] * self.pressure[:, :, 1]
