"""The trained agent of the baseline table: Stable-Baselines3 SAC on a suite task.

Needs stable-baselines3 and torch (``pip install torch==2.13.0 stable-baselines3`` or the
``[rl]`` extra; docs/suite.md says why torch is not in the default install). Per seed s:

- training: SAC (:data:`SAC_OPTIONS`: SB3's defaults but for a smaller network, a
  shorter warm-up and a discount of 0.98, i.e. a horizon of about 50 agent steps = 50 ms,
  which covers the valves' and the joints' response) on :data:`TRAIN_ENVS` copies of the
  task's Gymnasium env seeded 1000 (s + 1) + k (other episodes than the evaluation's),
  with SB3's running observation normalisation
  (VecNormalize: the observation's entries span 1e-3 to 1e3 in their own units; rewards
  as they are, each in [0, 1]), torch on one thread, for ``steps`` agent steps in all;
  the training episodes are the task's own (10 s for ``track``);
- evaluation: one deterministic episode from ``reset(seed=s)``, scored as every policy of
  ``hdfrms baselines`` is (:func:`hdfrms_mj.suite.baselines.episode`).
"""

from __future__ import annotations

import time
from importlib import metadata

SAC_OPTIONS = {"learning_starts": 1000, "gamma": 0.98, "batch_size": 128,
               "policy_kwargs": {"net_arch": [64, 64]}}
TRAIN_ENVS = 4
ALGORITHM = ("SB3 SAC (MlpPolicy 64x64, batch 128, gamma 0.98, 1000 warm-up steps, "
             f"VecNormalize obs, {TRAIN_ENVS} training envs)")


def available() -> bool:
    """Whether stable-baselines3 (and torch) can be imported."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        return False
    return True


def versions() -> dict:
    out = {}
    for dist in ("torch", "stable-baselines3"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _progress_callback(bar):
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            bar.update(self.training_env.num_envs)
            return True

    return Progress()


def train(task: str, steps: int, seed: int, bar=None, train_time_limit=None):
    """(policy, seconds): a trained SAC agent as a policy of the flat observation."""
    import gymnasium
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from hdfrms_mj import suite

    torch.set_num_threads(1)
    kwargs = None if train_time_limit is None else {"time_limit": train_time_limit}
    env_id = suite.ENV_IDS[task]
    venv = VecNormalize(DummyVecEnv([lambda: gymnasium.make(env_id, task_kwargs=kwargs)
                                     for _ in range(TRAIN_ENVS)]), norm_reward=False)
    venv.seed(1000 * (seed + 1))
    options = dict(SAC_OPTIONS, learning_starts=min(SAC_OPTIONS["learning_starts"],
                                                     steps // 2))
    model = SAC("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", **options)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, progress_bar=False,
                callback=None if bar is None else _progress_callback(bar))
    seconds = time.perf_counter() - t0
    venv.training = False

    def policy(obs):
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    return policy, seconds
