"""The plant: MuJoCo arm + hydraulic plugin + payload schedule, for one or a batch of runs.

>>> plant = Plant(load_preset("paper"), fidelity="paper", segments=10,
...               payload=PayloadSchedule.constant(600.0))
>>> hold = plant.reset(theta=(1.0, 0.1, 0.2))     # equilibrium start (H7)
>>> for _ in range(1000):
...     plant.step(hold)                           # valve currents (B, 3) in A

Every simulation of a batch has its own MjModel (the plugin writes joint damping and the
payload driver writes body masses) and MjData; they share the layout of one compiled arm.
A step that produces a non-finite state raises :class:`DivergenceError` naming the time and
the joint or actuator.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.actuators import ActuatorSet
from hdfrms_mj.plant.model import DEFAULT_SEGMENTS, JOINTS, ArmModel, build
from hdfrms_mj.plant.payload import PayloadDriver, PayloadSchedule
from hdfrms_mj.plant.plugin import PAPER, PHYSICAL, HydraulicPlugin

PAPER_INITIAL_THETA = (1.0, 0.1, 0.2)  # paper section 5


def static_hinge_angles(arm: ArmModel, model: mujoco.MjModel, theta, iterations: int = 50):
    """Link-3 hinge angles in static equilibrium under gravity at joint angles ``theta``.

    Solves k_i phi_i = -qfrc_bias_i(theta, phi) by fixed-point iteration (the beam is stiff
    against its own and the payload's weight, so it contracts fast).
    """
    data = mujoco.MjData(model)
    data.qpos[arm.joint_qpos] = theta
    k = model.jnt_stiffness[model.dof_jntid[arm.hinge_dof]]
    phi = np.zeros(arm.segments)
    for _ in range(iterations):
        data.qpos[arm.hinge_qpos] = phi
        mujoco.mj_forward(model, data)
        new = -data.qfrc_bias[arm.hinge_dof] / k
        if np.max(np.abs(new - phi)) < 1e-14:
            phi = new
            break
        phi = new
    return phi


def holding_torques(arm: ArmModel, model: mujoco.MjModel, theta, phi) -> np.ndarray:
    """Joint torques that hold the arm at rest at (theta, phi): qfrc_bias at zero velocity."""
    data = mujoco.MjData(model)
    data.qpos[arm.joint_qpos] = theta
    data.qpos[arm.hinge_qpos] = phi
    mujoco.mj_forward(model, data)
    return data.qfrc_bias[arm.joint_dof].copy()


class Plant:
    """B simulations of the hydraulic arm stepped together at 0.1 ms."""

    def __init__(self, preset: Preset, fidelity: str = PAPER, segments: int = DEFAULT_SEGMENTS,
                 payload: PayloadSchedule | float = 0.0, batch: int = 1):
        if isinstance(payload, int | float):
            payload = PayloadSchedule.constant(float(payload))
        if batch < 1:
            raise HdfrmsError(f"batch = {batch} must be at least 1")
        self.preset = preset
        self.fidelity = fidelity
        self.schedule = payload
        end_stops = fidelity == PHYSICAL and preset.physical.end_stops
        self.arm = build(preset, segments, payload.mass_at(0.0), end_stops=end_stops)
        self.batch = batch
        self.models = [self.arm.model] + [copy.deepcopy(self.arm.model) for _ in range(batch - 1)]
        self.datas = [mujoco.MjData(m) for m in self.models]
        self.payloads = [PayloadDriver(m, payload) for m in self.models]
        self.actuators = ActuatorSet.from_preset(preset)
        self.plugin = HydraulicPlugin(self.actuators, fidelity, batch, self.arm.model.opt.timestep,
                                      self.arm.joint_qpos, self.arm.joint_dof)
        self.plugin.bind(self.models, self.datas)
        self.dt = float(self.arm.model.opt.timestep)
        self.steps = 0
        self._bad = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADCTRL),
                     int(mujoco.mjtWarning.mjWARN_BADQVEL))

    @property
    def time(self) -> float:
        return self.datas[0].time

    def reset(self, theta=PAPER_INITIAL_THETA, equilibrium: bool = True) -> np.ndarray:
        """Put every simulation at rest at joint angles ``theta`` ((3,) or (B, 3)).

        With ``equilibrium`` the link-3 hinges take their static deflection and the hydraulic
        state holds the pose against gravity and the payload (H7). Returns the holding
        valve currents (B, 3) in A.
        """
        theta = np.broadcast_to(np.asarray(theta, float), (self.batch, 3))
        torques = np.zeros((self.batch, 3))
        for b, (model, data) in enumerate(zip(self.models, self.datas, strict=True)):
            mujoco.mj_resetData(model, data)
            self.payloads[b].update(0.0)
            phi = static_hinge_angles(self.arm, model, theta[b]) if equilibrium else 0.0
            data.qpos[self.arm.joint_qpos] = theta[b]
            data.qpos[self.arm.hinge_qpos] = phi
            if equilibrium:
                torques[b] = holding_torques(self.arm, model, theta[b], phi)
            mujoco.mj_forward(model, data)
        self.steps = 0
        return self.plugin.set_equilibrium(torques, theta)

    def step(self, current) -> None:
        """Advance every simulation by one 0.1 ms step under valve currents (B, 3) in A."""
        t = self.datas[0].time
        for driver in self.payloads:
            driver.update(t)
        self.plugin.before_step(self.models, self.datas, current)
        for model, data in zip(self.models, self.datas, strict=True):
            mujoco.mj_step(model, data)
        self.plugin.after_step(self.datas)
        self.steps += 1
        # a bad acceleration is caught at its step; everything else within 10 steps (1 ms)
        if self.steps % 10 == 0 or self.datas[0].warning[self._bad[0]].number:
            self._check(t)

    def _check(self, t: float, full: bool = False) -> None:
        for b, data in enumerate(self.datas):
            bad = [k for k in self._bad if data.warning[k].number]
            if bad or not math.isfinite(data.qvel.sum()):
                v = data.qvel[self.arm.joint_dof]
                where = JOINTS[int(np.argmax(~np.isfinite(v)))] if not np.all(
                    np.isfinite(v)) else "link 3"
                what = "actuator force" if bad == [self._bad[1]] else "acceleration"
                raise DivergenceError(
                    f"simulation {b} diverged at t = {t:.4f} s (step {self.steps}): "
                    f"non-finite or huge {what} at {where}"
                )
        self.plugin.check(t, full)

    # ---- readings (what sensors give) -------------------------------------------------------
    def theta(self) -> np.ndarray:
        """Joint angles (B, 3) in rad."""
        return np.array([d.qpos[self.arm.joint_qpos] for d in self.datas])

    def theta_dot(self) -> np.ndarray:
        """Joint rates (B, 3) in rad/s."""
        return np.array([d.qvel[self.arm.joint_dof] for d in self.datas])

    def hinge_angles(self) -> np.ndarray:
        """Link-3 hinge angles (B, N) in rad, the strain-gauge proxy."""
        return np.array([d.qpos[self.arm.hinge_qpos] for d in self.datas])

    def tip_position(self) -> np.ndarray:
        """Tip (payload) position (B, 3) in m, world frame, at the current qpos (mj_step
        leaves site_xpos at the start-of-step pose, so kinematics are recomputed)."""
        out = []
        for model, data in zip(self.models, self.datas, strict=True):
            mujoco.mj_kinematics(model, data)
            out.append(data.site_xpos[self.arm.tip_site].copy())
        return np.array(out)

    def payload_mass(self) -> np.ndarray:
        return np.array([p.mass_kg for p in self.payloads])
