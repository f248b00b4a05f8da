"""``hdfrms view``'s playback: the clock (which recorded frame is due), the plot panel's
envelope, and the Studio sim plugin driven as Studio drives it (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from hdfrms_mj.outputs.run_log import load_run_log
from hdfrms_mj.viewer.panel import envelope
from hdfrms_mj.viewer.playback import PlaybackClock

# -- playback logic -------------------------------------------------------------------------

def test_clock_plays_in_real_time_at_its_speed_and_stops_on_the_last_frame():
    t = np.arange(0, 1.0001, 1e-3)
    c = PlaybackClock(t)
    c.advance(100.0)  # anchors the wall clock
    assert c.index == 0
    c.advance(100.25)
    assert c.time == pytest.approx(0.25, abs=1e-9)
    c.set_speed(2.0, 100.25)
    c.advance(100.35)  # 0.1 s of wall time at 2x: 0.2 s of the recording
    assert c.time == pytest.approx(0.45, abs=1e-9)
    c.advance(200.0)
    assert c.index == t.size - 1 and not c.playing
    c.play(300.0)  # from the end, play starts over
    assert c.index == 0 and c.playing


def test_clock_seeks_to_the_nearest_instant_and_steps_frame_by_frame():
    t = np.array([0.0, 0.1, 0.2, 0.4])
    c = PlaybackClock(t, playing=False)
    c.seek_time(0.29)
    assert c.index == 2
    c.seek_time(0.31)
    assert c.index == 3
    c.seek_time(-5)
    assert c.index == 0
    c.seek_time(9)
    assert c.index == 3
    c.step(-2)
    assert c.index == 1 and not c.playing
    c.step(-9)
    assert c.index == 0
    assert not c.advance(10.0)  # paused: nothing moves


def test_envelope_keeps_every_extreme_within_its_point_budget():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 10, 100001)
    y = np.sin(t) + 0.01 * rng.standard_normal(t.size)
    y[51234] = 7.0  # a one-sample spike
    y[7] = -3.0
    tr, yr = envelope(t, y, 1000)
    assert tr.size <= 1000 and np.all(np.diff(tr) >= 0)
    assert yr.max() == 7.0 and yr.min() == -3.0
    assert tr[np.argmax(yr)] == t[51234]
    short = envelope(t[:50], y[:50], 1000)
    assert np.array_equal(short[1], y[:50])


# -- the Studio sim plugin, driven as Studio drives it -------------------------------------

class _Handle:
    """What PlaybackSim uses of Studio's ViewerHandle."""

    def __init__(self, model):
        import mujoco

        self.model, self.data = model, mujoco.MjData(model)
        self.sent = []

    def send_to_viewer(self, message):
        self.sent.append(message)

    def set_model(self, model):
        self.model = model


def test_studio_controls_drive_the_playback(short_log):
    from mujoco.studio import messages, sim
    from mujoco.studio.sim_history import SimHistorySnapshot

    from hdfrms_mj.viewer.playback import PlaybackSim, SeekEvent

    log = load_run_log(short_log)
    now = [0.0]
    plugin = PlaybackSim(log, playing=True, clock=lambda: now[0])
    plugin.handle = handle = _Handle(log["model"])
    step = messages.StepEvent(model=handle.model, data=handle.data)
    n = len(log["t"])

    def shown():
        return int(np.argmin(np.abs(log["t"] - handle.data.time)))

    plugin.on_step(step)  # anchors real time at frame 0
    now[0] = 0.5
    plugin.on_step(step)  # half a second later: the frame at 0.5 s, state and time
    assert handle.data.time == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_array_equal(handle.data.qpos, log["qpos"][shown()])
    timeline = [m for m in handle.sent if isinstance(m, SimHistorySnapshot)][-1]
    assert timeline.size == n and timeline.index == shown() - (n - 1)
    assert timeline.tail_time == log["t"][0] and timeline.head_time == log["t"][-1]

    # pause (Studio's Run/Pause button), then the timeline scrubber, then arrow keys
    plugin.on_step_control(messages.StepControlSnapshot(pause_state=sim.PauseState.NORMAL_PAUSED))
    now[0] = 2.0
    plugin.on_step(step)
    assert handle.data.time == pytest.approx(0.5, abs=1e-9)  # paused: nothing moves
    plugin.on_scrub(SimHistorySnapshot(index=-(n - 1) + 100))  # frame 100
    plugin.on_step(step)
    assert shown() == 100
    plugin.on_single_step(messages.SingleStepEvent())  # Right arrow at the head: one frame
    plugin.on_step(step)
    assert shown() == 101
    # a click in the plot panel
    plugin.on_seek(SeekEvent(time=1.2347))
    plugin.on_step(step)
    assert handle.data.time == pytest.approx(1.235, abs=1e-9)
    # double speed from here, then run to the end: playback stops and says so
    plugin.on_step_control(messages.StepControlSnapshot(pause_state=sim.PauseState.UNPAUSED,
                                                        speed=200.0))
    now[0] = 2.5
    plugin.on_step(step)
    assert handle.data.time == pytest.approx(1.235 + 1.0, abs=1e-6)
    now[0] = 100.0
    plugin.on_step(step)
    assert shown() == n - 1 and not plugin.clock.playing
    paused = [m for m in handle.sent if isinstance(m, messages.StepControlSnapshot)][-1]
    assert paused.pause_state == sim.PauseState.NORMAL_PAUSED
