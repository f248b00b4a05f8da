"""The sweep engine on Ray: a local instance or a cluster, tasks that are chunks of runs.

- :func:`session`: without an address, a new local Ray instance with ``workers`` CPUs (never
  a cluster found on the machine, never with its dashboard unless asked), stopped at the
  end; with ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``, that cluster (its address is
  checked first, so an unreachable one ends in one line within seconds). A Ray this process
  has already started (a notebook's own ``ray.init()``, or an enclosing :func:`session`) is
  used as it is and left running: its worker count and environment are its own.
- Every worker runs one thread (``OMP/OPENBLAS/MKL/NUMEXPR/NUMBA_NUM_THREADS=1`` through the
  job's ``runtime_env``) and stays alive between tasks, so the numba kernels are loaded from
  the on-disk cache once per worker, not once per run.
- :func:`execute`: the runs are cut into chunks of about ``TASK_TARGET_S`` seconds each (not
  one step, not one tiny run), at most ``workers`` chunks in flight. A chunk is a Ray
  generator task: it yields each run's row the moment the run ends, so the driver writes it
  at once (through Ray Client, ``ray://``, which has no generator tasks, a chunk's rows
  come at its end). A worker that dies is retried by Ray (``max_retries``); the retry's repeats of
  rows already received are dropped. Results do not depend on the number of workers or their
  order: every run's seed is fixed by its run id (:mod:`hdfrms_mj.sweep.spec`).
"""

from __future__ import annotations

import logging
import math
import os
import socket
import time
from collections import deque
from collections.abc import Callable
from contextlib import contextmanager

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.sweep.runner import run_one

INSTALL = ('the sweep engine (hdfrms sweep, table4 --workers or --address) needs Ray, which is '
           'not installed: pip install "hdfrms-mj[sweep]" (or pip install "ray[default]>=2.9")')
THREAD_ENV = {key: "1" for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                    "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                                    "NUMBA_NUM_THREADS")}
PASSED_ENV = ("NUMBA_CACHE_DIR", "MUJOCO_GL")
TASK_TARGET_S = 5.0  # seconds of work per task
RETRIES = 3  # Ray task retries for a worker that dies
OBJECT_STORE_BYTES = 256 * 1024**2  # rows are small; a local instance needs little


def require_ray():
    """The ``ray`` module, or one line saying how to install it."""
    try:
        import ray
    except ImportError:
        raise HdfrmsError(INSTALL) from None
    return ray


def local_cpus() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def runtime_env() -> dict:
    """What every worker's environment gets: one thread each, the driver's numba cache."""
    env = dict(THREAD_ENV)
    env.update({k: os.environ[k] for k in PASSED_ENV if k in os.environ})
    return {"env_vars": env}


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail in one line, within ``timeout_s``, if a cluster address cannot be reached."""
    if address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise HdfrmsError(f"--address {address!r} must be auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise HdfrmsError(f"cannot reach a Ray cluster at {address} "
                          f"({exc.strerror or exc})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


@contextmanager
def session(workers: int | None = None, address: str | None = None, dashboard: bool = False):
    """Ray for the duration of the block: a local instance or the cluster at ``address``
    (without an address, the Ray this process is already connected to, if any). A local
    instance starts without Ray's dashboard unless ``dashboard`` asks for it (a cluster's
    dashboard is the cluster's)."""
    ray = require_ray()
    if not address and ray.is_initialized():
        yield ray  # not ours to start or stop
        return
    if address:
        check_address(address)
    try:
        if address:
            ray.init(address=address, runtime_env=runtime_env(), logging_level=logging.ERROR,
                     log_to_driver=False)
        else:
            ray.init(address="local", num_cpus=workers or local_cpus(),
                     include_dashboard=bool(dashboard),
                     object_store_memory=OBJECT_STORE_BYTES, runtime_env=runtime_env(),
                     logging_level=logging.ERROR, log_to_driver=False)
    except Exception as exc:  # Ray's own errors (ConnectionError, RuntimeError, ...)
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise HdfrmsError(f"cannot connect to {where} ({_first_line(exc)})") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def streams(address: str | None) -> bool:
    """Whether rows can stream back run by run (not through Ray Client)."""
    return not (address or "").startswith("ray://")


def cluster_cpus(ray) -> int:
    """CPUs of the connected cluster (every node)."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def estimated_run_s(spec) -> float:
    """A rough cost of a run on one core (s): building it, then about a third of real time
    at N = 10 segments, growing with N (``hdfrms bench``)."""
    s = spec.scenario
    return 0.3 + 0.35 * s.duration_s * max(1.0, s.segments / 10)


def plan_chunks(specs: list, workers: int, chunk_runs: int = 0) -> list[list]:
    """Consecutive runs grouped into tasks of about TASK_TARGET_S each, with at least two
    tasks per worker where there are enough runs (so that the last ones finish together)."""
    if not specs:
        return []
    if not chunk_runs:
        mean_s = sum(estimated_run_s(s) for s in specs) / len(specs)
        chunk_runs = max(1, min(round(TASK_TARGET_S / mean_s),
                                math.ceil(len(specs) / (2 * max(1, workers)))))
    return [specs[i:i + chunk_runs] for i in range(0, len(specs), chunk_runs)]


def run_chunk(specs: list):
    """A Ray task: run each spec in turn and yield its row (with the node and process)."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    for spec in specs:
        row = run_one(spec)
        row["node_id"], row["pid"] = node, os.getpid()
        yield row


def run_chunk_whole(specs: list) -> list[dict]:
    """The same task returning all its rows at its end (Ray Client, ``ray://``, has no
    generator tasks)."""
    return list(run_chunk(specs))


def _take(ray, task, streaming: bool) -> tuple[list[dict], bool]:
    """(rows now available from a ready task, whether the task has ended)."""
    if not streaming:
        return ray.get(task), True
    try:
        ref = next(task)
    except StopIteration:
        return [], True
    return [ray.get(ref)], False


def execute(specs: list, *, workers: int, on_row: Callable[[dict], object],
            chunk_runs: int = 0, progress: bool = True, label: str = "sweep",
            done: int = 0, streaming: bool = True) -> dict:
    """Run ``specs`` on the connected Ray, calling ``on_row`` for each row as it arrives.

    At most ``workers`` tasks are in flight; ``streaming`` False (Ray Client) hands a
    chunk's rows over at its end. Returns the elapsed time (s), the rows received and the
    errors of tasks that failed even after their retries (their runs are missing).
    """
    from tqdm import tqdm

    ray = require_ray()
    task = ray.remote(run_chunk if streaming else run_chunk_whole).options(
        num_cpus=1, max_retries=RETRIES)
    queue, live, failures, received = deque(plan_chunks(specs, workers, chunk_runs)), [], [], 0
    bar = tqdm(total=len(specs) + done, initial=done, desc=label, unit="run",
               disable=not progress, smoothing=0.1)
    started = time.perf_counter()
    try:
        while queue or live:
            while queue and len(live) < workers:
                live.append(task.remote(queue.popleft()))
            ready, _ = ray.wait(live, num_returns=1, timeout=30.0)
            for item in ready:
                try:
                    rows, ended = _take(ray, item, streaming)
                except ray.exceptions.RayError as exc:
                    failures.append(_first_line(exc))
                    rows, ended = [], True
                if ended:
                    live.remove(item)
                for row in rows:
                    received += 1
                    on_row(row)
                    bar.update(1)
    finally:
        bar.close()
    return {"elapsed_s": time.perf_counter() - started, "received": received,
            "failures": failures}
