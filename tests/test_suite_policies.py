"""The suite's composite policy: the composite controller through the action interface."""

import pytest

gymnasium = pytest.importorskip("gymnasium")

from hdfrms_mj import suite  # noqa: E402  (registers the ids)
from hdfrms_mj.suite import baselines  # noqa: E402
from hdfrms_mj.suite.composite_policy import CompositePolicy  # noqa: E402


def test_payload_estimate_from_the_holding_pressures():
    """At the episode's first observation (the arm at rest, held by its hydraulics) the
    policy's estimate of the drawn payload is within 40 kg over the 0-600 kg range (the
    designer's rigid model against the flexible plant's static deflection)."""
    for seed in range(4):
        env = gymnasium.make(suite.ENV_IDS["track"], obs_type="dict",
                             task_kwargs={"measurements": True}).unwrapped
        obs, _ = env.reset(seed=seed)
        physics = env.dm_env.physics
        policy = CompositePolicy(physics.hydraulics.preset)
        chamber = obs["chamber_pressures"].reshape(3, 2) * policy.supply
        estimate = policy.estimate_payload(obs["joint_angles"], chamber)
        assert abs(estimate - physics.payload_mass()) < 40.0
        env.close()


@pytest.mark.slow
def test_composite_policy_tracks_better_than_the_pid_from_the_start():
    """A 0.3 s track episode (the start, where the initial offsets cost reward): the
    composite tracks closer than the PID on the same seed (RMS 0.0490 against 0.0495 rad),
    its actions stay in [-1, 1]. The v0 return does not rank them here: its tolerance reward
    saturates, and the two returns differ by 0.1 % (290.3 against 290.6 since the robust
    servo; the v1 tasks' reward ranks them, tests/test_suite_v1.py)."""
    composite = baselines.episode("track", "composite", seed=1, time_limit=0.3)
    pid = baselines.episode("track", "pid", seed=1, time_limit=0.3)
    assert composite["steps"] == pid["steps"] == 300
    assert composite["return"] == pytest.approx(pid["return"], rel=5e-3)
    assert composite["rms_error_rad"] < pid["rms_error_rad"]
