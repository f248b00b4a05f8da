"""Gymnasium environments over the dm_control tasks (``import hdfrms_mj.suite`` registers them).

>>> import gymnasium, hdfrms_mj.suite
>>> env = gymnasium.make("hdfrms/Track-v0", render_mode="rgb_array")
>>> obs, info = env.reset(seed=0)

``reset(seed=s)`` starts the episode that ``suite.load(task, task_kwargs={"random": s})``
starts (the task's RandomState is reseeded in place); a reset without a seed draws the next
episode from the same stream. Observations are the dm_control observations concatenated in
the task's key order (``obs_type="flat"``, a float64 Box) or a Dict of Boxes
(``obs_type="dict"``). Every key has finite bounds (:func:`observation_bounds`); readings
outside them are clipped to them (docs/suite.md says which bound is physical and which a
stated maximum). The episode ends with ``truncated`` at the task's time limit; a physics
error (a diverging plant) ends it with ``terminated`` and reward 0.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from dm_control.rl import control
from gymnasium import spaces

from hdfrms_mj.suite import checks, load
from hdfrms_mj.suite.batch import task_time_limit
from hdfrms_mj.trajectory import PAPER_SINUSOID

JOINT_ANGLE_MAX = math.pi  # rad: the cylinders' strokes keep every joint well inside
JOINT_RATE_MAX = 30.0  # rad/s: stated maximum (random actions into the end stops reach 18)
MODAL_DEFLECTION_MAX = 100.0  # cm of tip deflection per mode
MODAL_RATE_MAX = 1.0e4  # cm/s
HINGE_ANGLE_MAX = 0.5  # rad: stated (random episodes: below 0.03)
HINGE_RATE_MAX = 1.0e3  # rad/s: stated


def _reference_bounds() -> tuple[np.ndarray, np.ndarray]:
    """theta_d = c + a sin(w t + phase), rate a w cos(.): |theta_d - c| <= a, |rate| <= a w
    (hdfrms_mj.trajectory.PAPER_SINUSOID), with 1e-9 of slack for rounding."""
    offset, amp, omega, _ = (np.asarray(v, float) for v in PAPER_SINUSOID)
    high = np.concatenate([offset + amp, amp * omega]) + 1e-9
    low = np.concatenate([offset - amp, -amp * omega]) - 1e-9
    return low, high


def observation_bounds(physics, keys) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(low, high) per observation key, from the physics' preset where it gives them.

    Load pressures p_L / P_s: each chamber lies between cavitation and relief, so
    |p1 - p2| <= p_relief - p_cav. The target offset: tip and target both lie within the
    arm's reach L1 + L2 + L3 of the base, so each component is within 2 (L1 + L2 + L3) (m).
    """
    preset = physics.hydraulics.preset
    ph, mech = preset.physical, preset.mechanism
    p_max = (ph.relief_pressure_pa - ph.cavitation_pressure_pa) / preset.fluid.supply_pa
    reach = 2.0 * (mech.link1_length_m + mech.link2_length_m + mech.link3_length_m)
    ones = np.ones(3)
    hinges = np.ones(physics.hinge_angles().size)
    chamber = (ph.cavitation_pressure_pa / preset.fluid.supply_pa * np.ones(6),
               ph.relief_pressure_pa / preset.fluid.supply_pa * np.ones(6))
    table = {"joint_angles": (-JOINT_ANGLE_MAX * ones, JOINT_ANGLE_MAX * ones),
             "joint_rates": (-JOINT_RATE_MAX * ones, JOINT_RATE_MAX * ones),
             "load_pressures": (-p_max * ones, p_max * ones),
             "modal": (np.array([-MODAL_DEFLECTION_MAX] * 2 + [-MODAL_RATE_MAX] * 2),
                       np.array([MODAL_DEFLECTION_MAX] * 2 + [MODAL_RATE_MAX] * 2)),
             "reference": _reference_bounds(),
             "target_offset": (-reach * ones, reach * ones), "chamber_pressures": chamber,
             "target": (-reach * ones, reach * ones),  # v1: within the reach of the base
             "pose": (-JOINT_ANGLE_MAX * ones, JOINT_ANGLE_MAX * ones),  # v1: joint angles
             "hinge_angles": (-HINGE_ANGLE_MAX * hinges, HINGE_ANGLE_MAX * hinges),
             "hinge_rates": (-HINGE_RATE_MAX * hinges, HINGE_RATE_MAX * hinges)}
    return {key: table[key] for key in keys}


class HdfrmsEnv(gymnasium.Env):
    """One task of the suite as a Gymnasium environment (action: 3 valve currents in [-1, 1])."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1000}

    def __init__(self, task: str = "track", obs_type: str = "flat", render_mode=None,
                 width: int = 320, height: int = 240, camera_id: int = 0,
                 task_kwargs=None, environment_kwargs=None):
        if obs_type not in ("flat", "dict"):
            raise ValueError(f"obs_type must be 'flat' or 'dict', not {obs_type!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        self.task_name, self.obs_type, self.render_mode = task, obs_type, render_mode
        self.render_size, self.camera_id = (height, width), camera_id
        self.dm_env = load(task, task_kwargs, environment_kwargs)
        self.time_limit = task_time_limit(task, task_kwargs)  # s
        self.keys = tuple(self.dm_env.observation_spec())
        bounds = observation_bounds(self.dm_env.physics, self.keys)
        self.low = np.concatenate([bounds[k][0] for k in self.keys])
        self.high = np.concatenate([bounds[k][1] for k in self.keys])
        self.sizes = [bounds[k][0].size for k in self.keys]
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float64)
        if obs_type == "flat":
            self.observation_space = spaces.Box(self.low, self.high, dtype=np.float64)
        else:
            self.observation_space = spaces.Dict(
                {k: spaces.Box(lo, hi, dtype=np.float64) for k, (lo, hi) in bounds.items()})
        self.metadata = dict(self.metadata,
                             render_fps=round(1.0 / self.dm_env.control_timestep()))

    def flat(self, observation) -> np.ndarray:
        """The observation dict concatenated in key order and clipped to the bounds."""
        vec = np.concatenate([np.asarray(observation[k], np.float64).ravel()
                              for k in self.keys])
        return np.clip(vec, self.low, self.high)

    def _convert(self, observation):
        vec = self.flat(observation)
        if self.obs_type == "flat":
            return vec
        parts = np.split(vec, np.cumsum(self.sizes)[:-1])
        return {k: part for k, part in zip(self.keys, parts, strict=True)}

    def reset(self, *, seed=None, options=None):  # noqa: ARG002 (Gymnasium's signature)
        seed = checks.seed(seed)
        super().reset(seed=seed)
        if seed is not None:
            self.dm_env.task.random.seed(seed)
        time_step = self.dm_env.reset()
        return self._convert(time_step.observation), {}

    def step(self, action):
        action = checks.action(action)
        try:
            time_step = self.dm_env.step(action)
        except control.PhysicsError as exc:
            obs = self._convert(self.dm_env.task.get_observation(self.dm_env.physics))
            return obs, 0.0, True, False, {"physics_error": str(exc)}
        last = time_step.last()
        terminated = bool(last and time_step.discount == 0.0)
        return (self._convert(time_step.observation), float(time_step.reward), terminated,
                bool(last and not terminated), {})

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        height, width = self.render_size
        return self.dm_env.physics.render(height, width, camera_id=self.camera_id)

    def close(self):
        self.dm_env.close()

