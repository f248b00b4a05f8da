"""A batch of one task's environments stepped together: the vector env's hot path.

A single :class:`~hdfrms_mj.suite.gym.HdfrmsEnv` steps through dm_control's
``Environment.step``: per agent step the task's ``before_step``, ten plant substeps each
entered from Python (the payload update, the compiled plant step), the observation dict,
the reward, the wrapper's concatenation and clip. A :class:`BatchStepper` gives the same
numbers for a batch with less Python per environment:

- the ten substeps of an environment run in one compiled call (:func:`substeps`: the
  project's compiled plant step, MuJoCo's C ``mj_step`` included, in a compiled loop) when
  its payload is constant over the episode and the compiled path is available; otherwise
  the environment steps through its Physics as the single env does;
- the reference trajectory is evaluated once per distinct time in the batch;
- the observation rows are written in place into the batch's array, clipped once for the
  batch; the ``track`` reward (the tolerance of the joint errors) is computed for the batch
  in one call (``track`` v1: per environment, at its own phase, from the rows written).

Each environment's numbers are bit for bit those of a single env under the same seed and
actions (tests/test_gym.py): the same compiled step in the same order on the same state,
the same NumPy element-wise operations.
"""

from __future__ import annotations

import inspect

import mujoco as mj
import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards
from numba import njit

from hdfrms_mj.errors import DivergenceError
from hdfrms_mj.plant import compiled
from hdfrms_mj.suite import hydraulic_arm, tasks_v1
from hdfrms_mj.trajectory import paper_trajectory

_TRACK_KEYS = ("joint_angles", "joint_rates", "load_pressures", "modal", "reference")
_CONSTANT = 0.0  # the encoded kind of a constant payload schedule (hdfrms_mj.plant.payload)


@njit(cache=True)
def substeps(state, current, count):
    """``count`` plant steps under ``current`` (n,): (steps done, status of the last)."""
    for k in range(count):
        status = compiled.plant_step(state, current)
        if status != compiled.OK:
            return k, status
    return count, compiled.OK


def step_limit(env) -> float:
    """The agent steps of an episode of ``env`` (a HdfrmsEnv), as dm_control counts them."""
    return env.time_limit / env.dm_env.control_timestep()


def task_time_limit(task: str, task_kwargs) -> float:
    """The episode length (s) of ``task`` with ``task_kwargs``: given, or the task's default."""
    kwargs = task_kwargs or {}
    if "time_limit" in kwargs:
        return float(kwargs["time_limit"])
    return inspect.signature(hydraulic_arm.SUITE[task]).parameters["time_limit"].default


class BatchStepper:
    """Steps the HdfrmsEnvs ``envs`` (one task, flat observations) into rows of arrays."""

    def __init__(self, envs):
        self.envs = envs
        first = envs[0].dm_env
        self.physics = [env.dm_env.physics for env in envs]
        self.tasks = [env.dm_env.task for env in envs]
        kind = type(first.task)
        self.track = (kind in (hydraulic_arm.Track, tasks_v1.TrackV1)  # and no extra keys
                      and envs[0].keys == _TRACK_KEYS)
        self.v1 = kind is tasks_v1.TrackV1
        self.limit = step_limit(envs[0])
        self.substeps = control.compute_n_steps(first.control_timestep(),
                                                first.physics.timestep())
        self.low, self.high = envs[0].low, envs[0].high
        self.i_max = first.physics.hydraulics.i_max
        self.count = np.zeros(len(envs), np.int64)
        self.fast = np.zeros(len(envs), bool)
        sizes = envs[0].sizes
        self.cut = np.cumsum([0, *sizes])  # the flat observation's key slices
        self.keys = envs[0].keys

    # ---- reset --------------------------------------------------------------------------
    def reset_one(self, i: int, obs_row, seed=None) -> None:
        """Reset environment i (with ``seed``, or the next episode of its stream)."""
        obs_row[:] = self.envs[i].reset(seed=seed)[0]
        self.count[i] = 0
        physics = self.physics[i]
        plant = physics.plant
        self.fast[i] = (plant.fused and plant.payload is not None
                        and plant.payload.encoded[0] == _CONSTANT
                        and not plant.payload.changes_at(physics.data.time))

    # ---- step ---------------------------------------------------------------------------
    def step(self, rows, actions, obs, reward, terminated, truncated) -> None:
        """Step the environments ``rows`` (indices) under ``actions`` (K, 3); write their
        observations, rewards and flags at the same rows of the output arrays."""
        commands = np.clip(actions[rows], -1.0, 1.0) * self.i_max
        failed = []
        for n, i in enumerate(rows):
            if not self._advance(i, commands[n]):
                failed.append(i)
        for i in rows:
            self._observe(i, obs[i])
        reward[rows] = self._rewards(rows, obs)  # from the unclipped angles
        obs[rows] = np.clip(obs[rows], self.low, self.high)
        self.count[rows] += 1
        terminated[rows] = 0.0
        truncated[rows] = self.count[rows] >= self.limit
        for i in failed:  # as HdfrmsEnv.step on a physics error: reward 0, terminated
            reward[i], terminated[i], truncated[i] = 0.0, 1.0, 0.0

    def _advance(self, i: int, command) -> bool:
        """The action and the substeps of environment i; False on a physics error."""
        physics = self.physics[i]
        plant = physics.plant
        plant.views.command[0] = command
        try:
            if not self.fast[i]:  # the command is written: the task's before_step
                physics.step(self.substeps)
                return True
            with physics.check_invalid_state():
                first = plant.step_index()
                done, status = substeps(plant.state, plant.views.command[0], self.substeps)
                if status != compiled.OK:
                    try:
                        plant.raise_for(status, first + done)
                    except DivergenceError as exc:
                        raise control.PhysicsError(str(exc)) from exc
                mj.mj_kinematics(physics.model.ptr, physics.data.ptr)
        except control.PhysicsError:
            return False
        return True

    def _observe(self, i: int, row) -> None:
        """Observation row of environment i, unclipped (the batch clips)."""
        physics, cut = self.physics[i], self.cut
        if not self.track:
            observation = self.tasks[i].get_observation(physics)
            for k, key in enumerate(self.keys):
                row[cut[k]:cut[k + 1]] = observation[key]
            return
        row[cut[0]:cut[1]] = physics.joint_angles()
        row[cut[1]:cut[2]] = physics.joint_rates()
        row[cut[2]:cut[3]] = physics.load_pressures()
        row[cut[3]:cut[4]] = physics.modal_readings()

    def _rewards(self, rows, obs) -> np.ndarray:
        if not self.track:
            return np.array([self.tasks[i].get_reward(self.physics[i]) for i in rows])
        if self.v1:
            return self._rewards_v1(rows, obs)
        cut = self.cut
        times = np.array([self.physics[i].data.time for i in rows])
        theta = np.empty((len(rows), 3))
        index = np.asarray(rows)
        for t in np.unique(times):  # the reference, once per distinct time
            th, rate, _ = paper_trajectory(t)
            at = times == t
            obs[index[at], cut[4]:cut[5]] = np.concatenate([th, rate])
            theta[at] = th
        err = np.abs(obs[index, cut[0]:cut[1]] - theta)
        value = rewards.tolerance(err, bounds=(0, hydraulic_arm.TRACK_BOUND), margin=0.3,
                                  sigmoid="gaussian")
        return np.mean(value, axis=1)

    def _rewards_v1(self, rows, obs) -> np.ndarray:
        """``track`` v1: each environment's reference at its own phase (the task's cached
        one), the kernel reward of the unclipped angles, as ``TrackV1.get_reward``."""
        cut, out = self.cut, np.empty(len(rows))
        for n, i in enumerate(rows):
            task, physics = self.tasks[i], self.physics[i]
            th, rate = task.reference(physics)
            obs[i, cut[4]:cut[5]] = np.concatenate([th, rate])
            err = np.abs(obs[i, cut[0]:cut[1]] - th)
            out[n] = float(np.mean(tasks_v1.kernel(err, tasks_v1.TRACK_SCALE))) \
                - task.cost(physics)
        return out
