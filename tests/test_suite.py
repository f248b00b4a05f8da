"""The dm_control suite, checked as dm_control checks its own domains (issue 7)."""

import pickle

import numpy as np
import pytest
from dm_env import StepType

from hdfrms_mj import suite
from hdfrms_mj.params import load_preset
from hdfrms_mj.plant.payload import PayloadSchedule
from hdfrms_mj.suite.policies import PIDPolicy, episode_return, random_policy

TASKS = suite.TASKS


def _random_steps(env, n=200, seed=0):
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    steps = [env.reset()]
    for _ in range(n):
        steps.append(env.step(rng.uniform(spec.minimum, spec.maximum)))
    return steps


def test_suite_lists_its_tasks():
    v0 = {"track", "track_payload_change", "suppress_vibration", "reach"}
    assert set(TASKS) == v0 | {f"{task}_v1" for task in v0}
    assert set(suite.BENCHMARKING) <= set(suite.ALL_TASKS)


@pytest.mark.parametrize("task", TASKS)
def test_components_have_names_and_two_cameras(task):
    model = suite.load(task).physics.model
    for kind, size in [("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"),
                       ("site", "nsite"), ("camera", "ncam"), ("light", "nlight"),
                       ("texture", "ntex"), ("material", "nmat"), ("tendon", "ntendon"),
                       ("actuator", "nu"), ("sensor", "nsensor")]:
        for idx in range(getattr(model, size)):
            assert model.id2name(idx, kind) != "", (kind, idx)
    assert model.ncam >= 2


@pytest.mark.parametrize("task", TASKS)
def test_task_conforms_to_spec_and_observations_vary(task):
    env = suite.load(task, task_kwargs={"random": 0})
    obs_spec = env.observation_spec()
    action_spec = env.action_spec()
    np.testing.assert_array_equal(action_spec.minimum, -1.0)
    np.testing.assert_array_equal(action_spec.maximum, 1.0)
    steps = _random_steps(env)
    assert steps[0].step_type == StepType.FIRST and steps[0].discount is None
    for ts in steps:
        assert set(ts.observation) == set(obs_spec)
        for key, value in ts.observation.items():
            assert value.shape == obs_spec[key].shape and value.dtype == obs_spec[key].dtype
            assert np.all(np.isfinite(value)), key
        if ts.step_type != StepType.FIRST:
            assert isinstance(ts.reward, float) and 0.0 <= ts.reward <= 1.0
            assert 0.0 <= ts.discount <= 1.0
    for key in set(obs_spec) - {"pose", "target"}:  # v1's targets: constant in an episode
        stacked = np.array([ts.observation[key] for ts in steps])
        constant = np.all(stacked == stacked[0], axis=0)
        assert not np.any(constant), (key, constant)


@pytest.mark.parametrize("task", TASKS)
def test_out_of_range_actions_are_clipped(task):
    a = suite.load(task, task_kwargs={"random": 3})
    b = suite.load(task, task_kwargs={"random": 3})
    a.reset()
    b.reset()
    for _ in range(20):
        ta = a.step(np.array([5.0, -7.0, 2.0]))
        tb = b.step(np.array([1.0, -1.0, 1.0]))
    np.testing.assert_array_equal(ta.observation["joint_angles"], tb.observation["joint_angles"])


@pytest.mark.parametrize("task", TASKS)
def test_environment_is_deterministic_and_resets_are_random(task):
    first = _random_steps(suite.load(task, task_kwargs={"random": 5}), n=50)
    second = _random_steps(suite.load(task, task_kwargs={"random": 5}), n=50)
    for t1, t2 in zip(first, second, strict=True):
        assert t1.reward == t2.reward
        for key in t1.observation:
            np.testing.assert_array_equal(t1.observation[key], t2.observation[key])
    env = suite.load(task, task_kwargs={"random": 5})
    s1 = env.reset().observation["joint_angles"].copy()
    s2 = env.reset().observation["joint_angles"].copy()
    assert not np.array_equal(s1, s2)


@pytest.mark.parametrize("task", TASKS)
def test_flat_observation_and_no_shared_memory(task):
    env = suite.load(task, environment_kwargs={"flat_observation": True})
    ts = env.reset()
    assert list(ts.observation) == ["observations"]
    env = suite.load(task)
    obs1 = env.reset().observation
    obs2 = env.step(np.zeros(3)).observation
    for key in obs1:
        assert not np.shares_memory(obs1[key], obs2[key]), key


@pytest.mark.parametrize("task", ["track", "reach"])
def test_every_camera_renders_a_non_blank_frame(task):
    env = suite.load(task)
    env.reset()
    for camera in range(env.physics.model.ncam):
        frame = env.physics.render(120, 160, camera_id=camera)
        assert frame.shape == (120, 160, 3)
        assert frame.std() > 10  # not a blank image


def test_gymnasium_through_shimmy_steps_and_renders():
    shimmy = pytest.importorskip("shimmy")
    env = shimmy.DmControlCompatibilityV0(suite.load("track"), render_mode="rgb_array",
                                          render_kwargs={"width": 160, "height": 120})
    obs, _ = env.reset(seed=0)
    assert "joint_angles" in obs
    obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
    assert 0.0 <= reward <= 1.0 and not terminated
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.std() > 10
    env.close()


@pytest.mark.slow
def test_pid_policy_beats_random_on_track():
    pid_scores, random_scores = [], []
    for seed in range(3):
        kwargs = {"random": seed, "time_limit": 1.0}
        pid_scores.append(episode_return(suite.load("track", task_kwargs=kwargs),
                                         PIDPolicy(load_preset("feasible"))))
        random_scores.append(episode_return(suite.load("track", task_kwargs=kwargs),
                                            random_policy(np.random.default_rng(seed))))
    # printed for the record: pytest -s shows both means
    print(f"PID mean {np.mean(pid_scores):.3f}, random mean {np.mean(random_scores):.3f}")
    assert np.mean(pid_scores) > np.mean(random_scores) + 0.3


def test_paper_fidelity_is_selectable():
    env = suite.load("track", task_kwargs={"random": 0, "fidelity": "paper", "preset": "paper"})
    steps = _random_steps(env, n=50)
    assert all(np.all(np.isfinite(ts.observation["joint_angles"])) for ts in steps)
    assert env.physics.fidelity == "paper"


def _state(physics) -> bytes:
    """Everything a run carries (MuJoCo's state and the plant's userdata), as bytes."""
    d = physics.data
    return b"".join(np.ascontiguousarray(a).tobytes()
                    for a in (d.qpos, d.qvel, d.act, d.userdata, d.qacc_warmstart,
                              np.array([d.time])))


def _substeps(env) -> int:
    return int(round(env.control_timestep() / env.physics.timestep()))


@pytest.mark.parametrize("share_model", [False, True])
@pytest.mark.parametrize("task", TASKS)
def test_physics_copy_steps_bitwise_like_the_original(task, share_model):
    """dm_control assumes all state is in physics.data: a copy, given the same actions,
    steps bit for bit like the original for 100 agent steps (0.1 s, 1000 plant steps)."""
    env = suite.load(task, task_kwargs={"random": 2})
    env.reset()
    rng = np.random.default_rng(1)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, 3))
    twin = env.physics.copy(share_model=share_model)
    assert _state(twin) == _state(env.physics)
    n = _substeps(env)
    for _ in range(100):
        action = rng.uniform(-1, 1, 3)
        env.step(action)
        twin.set_valve_command(action)
        twin.step(n)
        assert _state(twin) == _state(env.physics)
    np.testing.assert_array_equal(twin.load_pressures(), env.physics.load_pressures())
    assert twin.payload_mass() == env.physics.payload_mass()


@pytest.mark.parametrize("task", TASKS)
def test_mpc_rollouts_on_copies_leave_the_original_untouched(task):
    """Copy (sharing the model), roll out 20 agent steps, discard, then step the original:
    it steps exactly as an untouched twin. The payload steps from 500 to 100 kg at 30 ms, so
    the rollouts run the shared model's payload mass ahead of the original's."""
    envs = [suite.load(task, task_kwargs={"random": 6}) for _ in range(2)]
    for env in envs:
        env.reset()
        env.physics.set_payload(PayloadSchedule.step(500.0, 100.0, 0.03))
    planner, plain = envs
    rng = np.random.default_rng(3)
    rollout_rng = np.random.default_rng(4)
    n = _substeps(planner)
    ahead = 0  # rollouts that ended with 100 kg while the original still had 500 kg
    for _ in range(50):
        scratch = planner.physics.copy(share_model=True)
        for _ in range(20):
            scratch.set_valve_command(rollout_rng.uniform(-1, 1, 3))
            scratch.step(n)
        ahead += scratch.payload_mass() == 100.0 and planner.physics.payload_mass() == 500.0
        del scratch
        action = rng.uniform(-1, 1, 3)
        a, b = planner.step(action), plain.step(action)
        assert _state(planner.physics) == _state(plain.physics)
        assert a.reward == b.reward
    assert ahead >= 10
    assert planner.physics.payload_mass() == 100.0  # the original reached it too, at 30 ms


def test_physics_survives_pickling():
    env = suite.load("track", task_kwargs={"random": 1})
    env.reset()
    clone = pickle.loads(pickle.dumps(env.physics))
    assert _state(clone) == _state(env.physics)
    env.physics.set_valve_command(np.full(3, 0.2))
    clone.set_valve_command(np.full(3, 0.2))
    env.physics.step(30)
    clone.step(30)
    assert _state(clone) == _state(env.physics)


def test_the_command_lines_task_list_is_the_suites():
    from hdfrms_mj.baselines_cli import TASKS as CLI_TASKS

    assert CLI_TASKS == suite.TASKS
