"""The trained agent of the baseline table: Stable-Baselines3 SAC on a suite task.

Needs stable-baselines3 and torch (``pip install torch==2.13.0 stable-baselines3`` or the
``[rl]`` extra; docs/suite.md says why torch is not in the default install). Per seed s:

- training: SAC (:data:`SAC_OPTIONS`: SB3's defaults but for a smaller network and batch,
  two gradient steps per vector step, a shorter warm-up and a discount of 0.95) on
  :data:`TRAIN_ENVS` environments of the task stepped together
  (:class:`hdfrms_mj.suite.sb3_batch.BatchVecEnv`), seeded 1000 (s + 1) + k (other episodes
  than the evaluation's), each decision held :data:`REPEAT` control steps (10 ms: the
  discount's horizon of 20 decisions is then 0.2 s, which covers the valves' and the
  joints' response; at 1 ms a decision barely moves the arm), with the tracking error as
  a feature and SB3's running observation normalisation (VecNormalize: the entries span
  1e-3 to 1e3 in their own units; rewards as they are), torch on one thread, for ``steps``
  agent steps in all; training episodes of :data:`TRAIN_EPISODE_S` (2 s): a reset puts the
  arm near the reference, where the reward's tolerance has a gradient, while random
  exploration over a 10 s episode carries it 0.5-1 rad away, where it has almost none;
- evaluation: one deterministic episode from ``reset(seed=s)``, scored as every policy of
  ``hdfrms baselines`` is (:func:`hdfrms_mj.suite.baselines.episode`).
"""

from __future__ import annotations

import time
from importlib import metadata

SAC_OPTIONS = {"learning_starts": 1000, "gamma": 0.95, "batch_size": 128,
               "gradient_steps": 2, "policy_kwargs": {"net_arch": [64, 64]}}
TRAIN_ENVS = 4
REPEAT = 10  # agent steps (ms) per decision
TRAIN_EPISODE_S = 2.0  # training episodes: each starts near the reference, where the reward
# has a gradient (at 0.6 rad of error the tolerance gives < 1e-3)
ALGORITHM = (f"SB3 SAC (MlpPolicy 64x64, batch 128, gamma 0.95, 2 gradient steps per "
             f"{TRAIN_ENVS} transitions, 1000 warm-up decisions, VecNormalize obs, decisions "
             f"held {REPEAT} ms, tracking error as a feature)")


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


def _progress_callback(bar, repeat: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            bar.update(self.training_env.num_envs * repeat)
            return True

    return Progress()


def train(task: str, steps: int, seed: int, bar=None, train_time_limit=None):
    """(policy, seconds): a SAC agent trained for ``steps`` agent steps (1 ms control steps,
    all training envs together) as a policy of the flat observation."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from hdfrms_mj.suite.sb3_batch import BatchVecEnv, agent_policy

    torch.set_num_threads(1)
    kwargs = {"time_limit": TRAIN_EPISODE_S if train_time_limit is None else train_time_limit}
    venv = VecNormalize(BatchVecEnv(task, TRAIN_ENVS, REPEAT, kwargs), norm_reward=False)
    venv.seed(1000 * (seed + 1))
    decisions = max(steps // REPEAT, 2 * TRAIN_ENVS)
    options = dict(SAC_OPTIONS, learning_starts=min(SAC_OPTIONS["learning_starts"],
                                                     decisions // 2))
    model = SAC("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", **options)
    t0 = time.perf_counter()
    model.learn(total_timesteps=decisions, progress_bar=False,
                callback=None if bar is None else _progress_callback(bar, REPEAT))
    seconds = time.perf_counter() - t0
    venv.training = False
    return agent_policy(model, venv, REPEAT, task.startswith("track")), seconds
