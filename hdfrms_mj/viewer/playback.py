"""Playing a recorded run back in MuJoCo Studio: which frame is shown, and the sim-side
plugin that shows it.

:class:`PlaybackClock` is plain logic (no Studio, no wall clock of its own): real-time play at
a speed, pause, single steps, seeks by index or time, stop at the end. :class:`PlaybackSim`
is the Studio simulation plugin that replaces stepping (``StepControl``) and the history
buffer (``SimHistory``): every sync it writes the recorded state of the current frame into
the authoritative MjData and reports the recording as Studio's timeline, so Studio's own
play/pause button, speed menu, timeline scrubber and arrow keys drive the playback. Nothing
is simulated again.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from mujoco.studio import messages, plugin, sim
from mujoco.studio.sim_history import SimHistorySnapshot

# Seconds the sim loop yields per sync: the browser shows at most 60 states a second.
_YIELD_S = 0.004
# ... and while no page is connected: a sync 10 times a second (0.2 % of a core against 6.5 %
# at 250 a second); a page that connects is served within this time.
IDLE_YIELD_S = 0.1
# The timeline is described again at least this often (s), for a viewer that (re)connects.
_REPORT_EVERY_S = 0.25


class PlaybackClock:
    """The frame of a recording (instants ``t``) to show at a wall-clock time ``now``."""

    def __init__(self, t, playing: bool = True):
        self.t = np.asarray(t, float)
        self.index = 0
        self.playing = playing
        self.speed = 1.0  # simulated seconds per wall-clock second
        self._anchor: tuple[float, float] | None = None  # (wall time, recorded time)

    @property
    def n(self) -> int:
        return self.t.size

    @property
    def time(self) -> float:
        return float(self.t[self.index])

    def play(self, now: float) -> None:
        if self.index >= self.n - 1:  # at the end: play again from the start
            self.index = 0
        self.playing = True
        self._anchor = (now, self.time)

    def pause(self) -> None:
        self.playing = False
        self._anchor = None

    def set_speed(self, speed: float, now: float) -> None:
        if speed > 0 and speed != self.speed:
            self.speed = float(speed)
            if self.playing:
                self._anchor = (now, self.time)

    def seek(self, index: int, now: float | None = None) -> None:
        self.index = int(min(max(index, 0), self.n - 1))
        if self.playing and now is not None:
            self._anchor = (now, self.time)

    def seek_time(self, time_s: float, now: float | None = None) -> None:
        """Go to the recorded instant nearest ``time_s``."""
        i = int(np.searchsorted(self.t, time_s))
        if i > 0 and (i == self.n or time_s - self.t[i - 1] <= self.t[i] - time_s):
            i -= 1
        self.seek(i, now)

    def step(self, frames: int) -> None:
        """Pause and move ``frames`` recorded frames (negative: back)."""
        self.pause()
        self.seek(self.index + frames)

    def advance(self, now: float) -> bool:
        """Move to the frame due at ``now`` while playing; stop on the last frame. Returns
        whether the frame changed."""
        if not self.playing:
            return False
        if self._anchor is None:
            self._anchor = (now, self.time)
        wall0, t0 = self._anchor
        target = t0 + (now - wall0) * self.speed + 1e-9  # wall-clock rounding
        i = int(np.searchsorted(self.t, target, side="right")) - 1
        i = min(max(i, self.index), self.n - 1)
        changed = i != self.index
        self.index = i
        if i == self.n - 1:
            self.pause()
        return changed


@dataclasses.dataclass(frozen=True)
class SeekEvent(messages.Event):
    """Viewer to sim: show the recorded instant nearest ``time`` (s), paused."""

    time: float


class PlaybackSim(plugin.SimPlugin):
    """Sim-side playback of a run log (from :func:`~hdfrms_mj.outputs.run_log.load_run_log`)."""

    def __init__(self, log: dict, playing: bool = True, clock=time.monotonic,
                 watched=lambda: True):
        """``watched()``: whether a page is connected (else the loop idles, IDLE_YIELD_S)."""
        self._watched = watched
        self.model = log["model"]
        self.qpos = np.asarray(log["qpos"], float)
        self.clock = PlaybackClock(log["t"], playing)
        self._now = clock
        self._shown = -1  # frame last written into MjData
        self._pause_sent: sim.PauseState | None = None
        self._reported_at = -float("inf")

    # -- what the viewer is told ----------------------------------------------------------

    def _pause_state(self) -> sim.PauseState:
        return sim.PauseState.UNPAUSED if self.clock.playing else sim.PauseState.NORMAL_PAUSED

    def _report(self) -> None:
        c = self.clock
        self._reported_at = self._now()
        self.handle.send_to_viewer(SimHistorySnapshot(
            size=c.n, index=c.index - (c.n - 1), head_time=float(c.t[-1]),
            tail_time=float(c.t[0])))

    def _report_pause(self) -> None:
        """Tell the viewer's play button about a pause state the sim decided (end reached,
        scrub), not one the viewer asked for."""
        state = self._pause_state()
        if state != self._pause_sent:
            self._pause_sent = state
            self.handle.send_to_viewer(messages.StepControlSnapshot(
                pause_state=state, speed=100.0 * self.clock.speed))

    def _show(self, data) -> None:
        import mujoco

        i = self.clock.index
        if i == self._shown:
            return
        data.qpos[:] = self.qpos[i]
        data.qvel[:] = 0.0
        data.time = float(self.clock.t[i])
        mujoco.mj_forward(self.model, data)
        self._shown = i
        self._report()

    # -- Studio handlers ------------------------------------------------------------------

    @messages.handler
    def on_load_model(self, event: messages.LoadModelEvent) -> bool:
        """The run's own model only: files dropped on the page are not loaded."""
        if self.handle.model is None:
            self.handle.set_model(self.model)
        elif event.path:
            print(f"hdfrms view: ignored {event.path} (this viewer plays back one run)",
                  flush=True)
        return True

    @messages.handler
    def on_post_model(self, _: messages.PostModelEvent) -> None:
        self._shown = -1
        self._pause_sent = None

    @messages.handler
    def on_step_control(self, event: messages.StepControlSnapshot) -> bool:
        now = self._now()
        self.clock.set_speed(event.speed / 100.0, now)
        if event.pause_state == sim.PauseState.UNPAUSED and not self.clock.playing:
            self.clock.play(now)
        elif event.pause_state != sim.PauseState.UNPAUSED:
            self.clock.pause()
        self._pause_sent = self._pause_state()
        return True

    @messages.handler
    def on_pause(self, event: messages.RequestPauseEvent) -> bool:
        if event.pause_state == sim.PauseState.UNPAUSED:
            self.clock.play(self._now())
        else:
            self.clock.pause()
        self._report_pause()
        return True

    @messages.handler
    def on_single_step(self, _: messages.SingleStepEvent) -> bool:
        self.clock.step(+1)
        self._report_pause()
        return True

    @messages.handler
    def on_scrub(self, snapshot: SimHistorySnapshot) -> bool:
        """Studio's timeline and arrow keys: index 0 is the last frame, 1 - n the first."""
        self.clock.pause()
        self.clock.seek(self.clock.n - 1 + snapshot.index)
        self._report_pause()
        self._report()
        return True

    @messages.handler
    def on_seek(self, event: SeekEvent) -> bool:
        self.clock.pause()
        self.clock.seek_time(event.time)
        self._report_pause()
        return True

    @messages.handler
    def on_reset(self, _: messages.ResetEvent) -> bool:
        self.clock.seek(0, self._now())
        self._shown = -1
        return True

    @messages.handler
    def on_step(self, event: messages.StepEvent) -> bool:
        """Replaces physics stepping: show the frame that is due, then yield."""
        now = self._now()
        self.clock.advance(now)
        self._show(event.data)
        if now - self._reported_at > _REPORT_EVERY_S:
            self._report()
        self._report_pause()
        time.sleep(_YIELD_S if self._watched() else IDLE_YIELD_S)
        return True
