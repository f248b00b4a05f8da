"""The suite's vector environment: K simulations stepped in batches, without a pipe per step.

``gymnasium.make_vec("hdfrms/Track-v0", num_envs=K)`` returns :class:`HdfrmsVectorEnv`. Its
K environments are :class:`~hdfrms_mj.suite.gym.HdfrmsEnv` instances split into ``workers``
contiguous batches; each worker process (one thread) steps its batch in a loop and writes
observations, rewards and flags into shared memory, so one step costs one short message per
worker, not one pickled round trip per environment. ``workers=0`` steps all K in the main
process. Environment i steps bit for bit like a single ``HdfrmsEnv`` reset with seed s + i
under the same actions (tests/test_gym.py). Autoreset is Gymnasium 1.x's ``NEXT_STEP``: the
step after an episode's last one resets that environment and returns its first observation
with reward 0 and both flags False. ``vectorization_mode="sync"`` / ``"async"`` give
Gymnasium's own vector envs over the same single env.
"""

from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hdfrms_mj import inputs
from hdfrms_mj.suite import checks
from hdfrms_mj.suite.batch import BatchStepper
from hdfrms_mj.suite.gym import HdfrmsEnv

_FIELDS = (("obs", None), ("action", 3), ("reward", 1), ("terminated", 1), ("truncated", 1))


class _Batch:
    """A contiguous slice of the vector's environments, stepped by a
    :class:`~hdfrms_mj.suite.batch.BatchStepper` into views of its rows of the arrays."""

    def __init__(self, env_kwargs: dict, rows: range, arrays: dict, first=None):
        self.envs = [first] if first is not None else []
        self.envs += [HdfrmsEnv(**env_kwargs) for _ in range(len(rows) - len(self.envs))]
        self.stepper = BatchStepper(self.envs)
        sl = slice(rows.start, rows.stop)
        self.obs, self.action = arrays["obs"][sl], arrays["action"][sl]
        self.flags = tuple(arrays[k][sl] for k in ("reward", "terminated", "truncated"))
        self.done = np.zeros(len(rows), bool)

    def reset(self, seeds) -> None:
        for i, seed in enumerate(seeds):
            self.stepper.reset_one(i, self.obs[i], seed)
        self.done[:] = False
        for flag in self.flags:
            flag[:] = 0.0

    def step(self) -> None:
        reward, term, trunc = self.flags
        for i in np.flatnonzero(self.done):  # NEXT_STEP autoreset: this step only resets
            self.stepper.reset_one(i, self.obs[i])
            reward[i], term[i], trunc[i] = 0.0, 0.0, 0.0
        live = np.flatnonzero(~self.done)
        if live.size:
            self.stepper.step(live, self.action, self.obs, reward, term, trunc)
        self.done[:] = False
        self.done[live] = (term[live] != 0.0) | (trunc[live] != 0.0)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _views(buffer, num_envs: int, obs_size: int) -> dict:
    """The vector's arrays (float64, one row per environment) laid over ``buffer``."""
    arrays, offset = {}, 0
    for name, width in _FIELDS:
        width = obs_size if width is None else width
        arrays[name] = np.ndarray((num_envs, width), np.float64, buffer, offset)
        offset += 8 * num_envs * width
    for name in ("reward", "terminated", "truncated"):
        arrays[name] = arrays[name][:, 0]
    return arrays


def _doubles(num_envs: int, obs_size: int) -> int:
    return num_envs * sum(obs_size if w is None else w for _, w in _FIELDS)


def _worker(conn, env_kwargs, rows, block, num_envs, obs_size) -> None:
    """A worker process's loop: build its batch, then reset / step / close on request."""
    batch = None
    try:
        batch = _Batch(env_kwargs, rows, _views(memoryview(block).cast("B"), num_envs,
                                                obs_size))
        conn.send("ready")
        while True:
            command, payload = conn.recv()
            if command == "close":
                break
            if command == "step":
                batch.step()
            else:
                batch.reset(payload)
            conn.send("ok")
    finally:
        if batch is not None:
            batch.close()
        conn.close()


def default_workers(num_envs: int) -> int:
    """One worker per available core, at most one per environment; 0 (in the main process)
    when that is a single worker."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = min(num_envs, cores or 1)
    return 0 if workers <= 1 else workers


class HdfrmsVectorEnv(VectorEnv):
    """K environments of one task in ``workers`` processes (0: in this process)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, task: str = "track", workers: int | None = None,
                 context: str = "spawn", task_kwargs=None, environment_kwargs=None,
                 obs_type: str = "flat"):
        if obs_type != "flat":
            raise ValueError("the vector environment gives flat observations only")
        self.num_envs = num_envs
        self.workers = default_workers(num_envs) if workers is None else workers
        env_kwargs = {"task": task, "task_kwargs": task_kwargs,
                      "environment_kwargs": environment_kwargs}
        probe = HdfrmsEnv(**env_kwargs)
        self.single_observation_space = probe.observation_space
        self.single_action_space = probe.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = dict(self.metadata, render_fps=probe.metadata["render_fps"])
        obs_size = probe.observation_space.shape[0]
        self._procs, self._conns, self._batches = [], [], []
        if self.workers == 0:
            buffer = bytearray(8 * _doubles(num_envs, obs_size))
            self._arrays = _views(buffer, num_envs, obs_size)
            self._batches = [_Batch(env_kwargs, range(num_envs), self._arrays, first=probe)]
        else:
            probe.close()
            self._start(env_kwargs, obs_size, context)
        self.closed = False

    def _start(self, env_kwargs: dict, obs_size: int, context: str) -> None:
        k = self.num_envs
        ctx = mp.get_context(context)
        block = ctx.RawArray("d", _doubles(k, obs_size))
        self._arrays = _views(memoryview(block).cast("B"), k, obs_size)
        edges = np.linspace(0, k, self.workers + 1).round().astype(int)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, daemon=True,
                               args=(child, env_kwargs, range(int(lo), int(hi)),
                                     block, k, obs_size))
            proc.start()
            child.close()
            self._procs.append(proc)
            self._conns.append((parent, range(int(lo), int(hi))))
        for conn, _ in self._conns:
            try:
                ready = conn.recv()
            except EOFError:  # it exited before building its batch
                ready = None
            if ready != "ready":
                self._stop_workers()
                raise RuntimeError(
                    "a vector-env worker exited before it started: its processes are spawned "
                    "and import the main module, so a script must create the vector env under "
                    "`if __name__ == \"__main__\":` (or pass workers=0)")

    def _stop_workers(self) -> None:
        for proc in self._procs:
            proc.kill()
            proc.join(timeout=10)
        for conn, _ in self._conns:
            conn.close()
        self._procs, self._conns = [], []

    def _call(self, command: str, seeds=None) -> None:
        if self.workers == 0:
            if command == "step":
                self._batches[0].step()
            else:
                self._batches[0].reset(seeds)
            return
        for conn, rows in self._conns:
            conn.send((command, None if seeds is None else [seeds[i] for i in rows]))
        for conn, _ in self._conns:
            conn.recv()

    def reset(self, *, seed=None, options=None):  # noqa: ARG002 (Gymnasium's signature)
        """Seeds s, s + 1, ... (an int), one per environment (a list), or None."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int) and not isinstance(seed, bool):
            seeds = [checks.seed(seed + i, f"seed {seed} + {i}") for i in range(self.num_envs)]
        else:
            try:
                seeds = [checks.seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            except TypeError:
                raise checks.SuiteInputError(f"seed {inputs.safe_repr(seed)} must be an "
                                             "integer, a list of them or None") from None
        if len(seeds) != self.num_envs:
            raise checks.SuiteInputError(f"{len(seeds)} seeds for {self.num_envs} "
                                         "environments")
        self._call("reset", seeds)
        return self._arrays["obs"].copy(), {}

    def step(self, actions):
        self._arrays["action"][:] = checks.action(actions, (self.num_envs, 3), "actions")
        self._call("step")
        a = self._arrays
        return (a["obs"].copy(), a["reward"].copy(), a["terminated"] != 0.0,
                a["truncated"] != 0.0, {})

    def close_extras(self, **kwargs) -> None:  # noqa: ARG002 (Gymnasium's signature)
        for conn, _ in self._conns:
            conn.send(("close", None))
        for proc in self._procs:
            proc.join(timeout=10)
        for conn, _ in self._conns:
            conn.close()
        for batch in self._batches:
            batch.close()
        self._arrays = None
