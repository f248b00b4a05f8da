"""Progress on the terminal: tqdm bars for the Python API's ``progress(label, t_s, total_s)``,
and one line when numba starts compiling the package's kernels.

numba compiles a kernel on its first call and caches it on disk (``cache=True``): a cold first
run spends about 30 s compiling before it simulates anything. :func:`announce_compiles` says
so in one line, the moment the first of the package's kernels starts compiling (numba's
``numba:compile`` event, which a kernel loaded from the cache does not raise), and keeps the
time the last compile ended: a bar of :class:`ProgressBars` counts its time from then, so
its estimate is of the simulation, not of the compiler.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

OURS = ("hdfrms_mj", "controllers")  # the packages whose kernels the line is about
# the commands that run the closed loop: on a cold cache their line comes at once
CLOSED_LOOP = ("run", "demo", "learning", "table4", "bench", "baselines", "warmup")
_state = {"listening": False, "announced": False, "depth": 0, "ready_at": 0.0}


def cache_location() -> str:
    """Where numba keeps the compiled kernels (``NUMBA_CACHE_DIR`` if set)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if folder:
        return folder
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "**", "__pycache__")


def closed_loop_cached() -> bool:
    """Whether numba's cache holds the fused closed loop (``fast_step.run_steps``'s index
    file), looked for where numba keeps it: ``NUMBA_CACHE_DIR``, ``__pycache__`` beside the
    source, or the user's cache folder (a source folder numba cannot write)."""
    pattern = "fast_step.run_steps-*.nbi"
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if folder:
        return any(Path(folder).rglob(pattern))
    runs = Path(__file__).resolve().parents[1] / "runs"
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
    return any((runs / "__pycache__").glob(pattern)) or (
        not os.access(runs, os.W_OK) and user.is_dir() and any(user.rglob(pattern)))


def compile_line() -> str:
    """The line printed before the first compile of a process."""
    return ("compiling the simulation's kernels (numba), about 30 s the first time; cached "
            f"after in {cache_location()} (`hdfrms warmup` compiles them all)")


def kernels_ready_at() -> float:
    """``time.time()`` when the last compile of this process ended (0.0: none yet)."""
    return _state["ready_at"]


def _say(line: str) -> None:
    if "tqdm" in sys.modules:  # above a bar on the screen, if one is
        sys.modules["tqdm"].tqdm.write(line, file=sys.stderr)
    else:  # no bar yet (the early line): tqdm not loaded for it
        print(line, file=sys.stderr)
    sys.stderr.flush()


def announce_compiles(command: str | None = None) -> None:
    """From now on in this process, say in one line (stderr) when the package's first kernel
    starts compiling, and record when compiles end (:func:`kernels_ready_at`). Once per
    process; the command line calls it before any ``command`` runs: for those of
    :data:`CLOSED_LOOP` the line comes at once where the cache lacks the closed loop
    (:func:`closed_loop_cached`), before the imports and the model are built."""
    if command in ("scenarios", "view"):  # they compile nothing: numba is not loaded
        return
    if command in CLOSED_LOOP and not _state["announced"] and not closed_loop_cached():
        _state["announced"] = True
        _say(compile_line())
    if _state["listening"]:
        return
    from numba.core import event

    class _Notice(event.Listener):
        def on_start(self, ev):
            _state["depth"] += 1
            module = getattr(getattr(ev.data.get("dispatcher"), "py_func", None),
                             "__module__", None) or ""
            if not _state["announced"] and module.split(".")[0] in OURS:
                _state["announced"] = True
                _say(compile_line())

        def on_end(self, ev):
            del ev
            _state["depth"] = max(_state["depth"] - 1, 0)
            if _state["depth"] == 0:
                _state["ready_at"] = time.time()

    event.register("numba:compile", _Notice())
    _state["listening"] = True


class ProgressBars:
    """A tqdm bar per simulation, from the API's ``progress(label, t_s, total_s)``; a bar's
    clock starts again when numba finishes compiling (its estimate is of the run only)."""

    def __init__(self):
        self.bar = None

    def __call__(self, label: str, t: float, total: float) -> None:
        from tqdm import tqdm

        if self.bar is None or t == 0.0:  # a run starts
            self.close()
            self.bar = tqdm(total=round(total, 3), unit="s", desc=label, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f}"
                                       " s sim [{elapsed}<{remaining}]")
        ready = kernels_ready_at()
        if ready > self.bar.start_t:  # compiled since the bar started: time the run alone
            self.bar.start_t = ready
        self.bar.n = round(min(t, total), 3)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
