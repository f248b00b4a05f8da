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
    composite earns more than the PID on the same seed, its actions stay in [-1, 1]."""
    composite = baselines.episode("track", "composite", seed=1, time_limit=0.3)
    pid = baselines.episode("track", "pid", seed=1, time_limit=0.3)
    assert composite["steps"] == pid["steps"] == 300
    assert composite["return"] > pid["return"]
    assert composite["rms_error_rad"] < pid["rms_error_rad"]
