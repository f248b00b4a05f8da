"""The training environments of the SAC agent: a Stable-Baselines3 VecEnv over one batch.

Imports stable-baselines3 (only :mod:`hdfrms_mj.suite.rl` imports this module). K
environments of a task, stepped in this process by the vector env's
:class:`~hdfrms_mj.suite.batch.BatchStepper` (the same numbers as K single envs), presented
with SB3's conventions: an episode that ends is reset in the same step, its last
observation in ``infos[i]["terminal_observation"]`` and ``"TimeLimit.truncated"`` set on a
time limit. Two choices of the agent, both applied identically when it is evaluated
(:func:`agent_policy`):

- action repeat R: each agent decision is held for R control steps (R ms), its reward the
  sum of theirs; the decision rate R ms is the agent's, the env still acts every 1 ms;
- features: the tracking error theta_d - theta (rad) appended to the observation of the
  track tasks (a difference of two of its entries, which the running normalisation would
  otherwise scale apart).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from hdfrms_mj.suite import checks
from hdfrms_mj.suite.batch import BatchStepper
from hdfrms_mj.suite.gym import HdfrmsEnv


def features(obs: np.ndarray, track: bool) -> np.ndarray:
    """The agent's input for flat observations (..., n): with the tracking error on track."""
    if not track:
        return obs
    return np.concatenate([obs, obs[..., 13:16] - obs[..., 0:3]], axis=-1)


class BatchVecEnv(VecEnv):
    """``count`` environments of ``task`` for SB3, each decision held ``repeat`` steps."""

    def __init__(self, task: str, count: int, repeat: int = 1, task_kwargs=None):
        self.envs = [HdfrmsEnv(task=task, task_kwargs=task_kwargs) for _ in range(count)]
        self.stepper = BatchStepper(self.envs)
        self.repeat = repeat
        self.track = task.startswith("track")
        single = self.envs[0].observation_space
        low, high = features(single.low, self.track), features(single.high, self.track)
        if self.track:  # the error's bound: the angles' and the reference's together
            low[-3:], high[-3:] = single.low[13:16] - single.high[:3], \
                single.high[13:16] - single.low[:3]
        space = spaces.Box(low, high, dtype=np.float64)
        super().__init__(count, space, self.envs[0].action_space)
        n = single.shape[0]
        self.obs = np.zeros((count, n))
        self.flags = np.zeros((3, count))  # reward, terminated, truncated of one step
        self.actions = np.zeros((count, 3))

    def reset(self):
        for i in range(self.num_envs):
            self.stepper.reset_one(i, self.obs[i], self._seeds[i])
        self._reset_seeds()
        return features(self.obs, self.track).copy()

    def step_async(self, actions) -> None:
        self.actions[:] = checks.action(actions, (self.num_envs, 3), "actions")

    def step_wait(self):
        total = np.zeros(self.num_envs)
        ended = np.zeros(self.num_envs, bool)
        truncated = np.zeros(self.num_envs, bool)
        reward, term, trunc = self.flags
        for _ in range(self.repeat):
            rows = np.flatnonzero(~ended)
            if rows.size == 0:
                break
            self.stepper.step(rows, self.actions, self.obs, reward, term, trunc)
            total[rows] += reward[rows]
            done = (term[rows] != 0.0) | (trunc[rows] != 0.0)
            truncated[rows] = trunc[rows] != 0.0
            ended[rows] = done
        out = features(self.obs, self.track).copy()
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(ended):
            infos[i] = {"terminal_observation": out[i].copy(),
                        "TimeLimit.truncated": bool(truncated[i])}
            self.stepper.reset_one(i, self.obs[i])
            out[i] = features(self.obs[i], self.track)
        return out, total, ended.copy(), infos

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.envs[i], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        for i in self._indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.envs[i], method_name)(*method_args, **method_kwargs)
                for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):  # noqa: ARG002 (SB3's signature)
        return [False for _ in self._indices(indices)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices


def agent_policy(model, normalizer, repeat: int, track: bool):
    """The trained agent as a policy of the flat observation, holding each decision for
    ``repeat`` calls (one call per 1 ms control step), as in training."""
    state = {"count": 0, "action": None}

    def policy(obs):
        if state["count"] % repeat == 0:
            x = normalizer.normalize_obs(features(np.asarray(obs, float), track))
            state["action"] = model.predict(x, deterministic=True)[0]
        state["count"] += 1
        return state["action"]

    return policy
