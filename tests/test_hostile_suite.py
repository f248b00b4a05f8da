"""The suite refuses bad seeds, task arguments and actions (issue 31, item 5) with
:class:`~hdfrms_mj.suite.checks.SuiteInputError`: the project's one-line error and a
``ValueError``, as Gymnasium's users expect. Before: ``task_kwargs={"random": -1}`` raised
NumPy's ValueError from deep inside dm_control, a NaN action a PhysicsError a step later,
an action of the wrong shape NumPy's broadcasting error (or, in the vector environment, a
silent reshape of a (3, N) array)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj import suite
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.suite.checks import SuiteInputError

pytestmark = pytest.mark.xdist_group("hostile_suite")  # module fixtures once

SHORT = {"time_limit": 0.01, "random": 0}


def _refused(call, *words) -> str:
    with pytest.raises(SuiteInputError) as info:
        call()
    assert isinstance(info.value, HdfrmsError) and isinstance(info.value, ValueError)
    text = str(info.value)
    assert "\n" not in text and all(w in text for w in words), text
    return text


@pytest.mark.parametrize("kwargs,words", [
    ({"random": -1}, ("task_kwargs['random'] = -1", "0 to 2**32 - 1")),
    ({"random": 2**32}, ("out of range",)),
    ({"random": 1.5}, ("must be an integer seed",)),
    ({"random": True}, ("must be an integer seed",)),
    ({"random": "0"}, ("must be an integer seed",)),
    ({"randon": 0}, ("unknown key 'randon'", "did you mean 'random'?")),
    ({"time_limit": math.nan}, ("time_limit",)),
    ({"time_limit": -1.0}, ("time_limit",)),
    ({"fidelity": "physicl"}, ("physical or paper", "did you mean 'physical'?")),
    ({"preset": "\x1b[31m"}, ("control characters",)),
])
def test_bad_task_kwargs_are_refused(kwargs, words):
    _refused(lambda: suite.load("track", task_kwargs=kwargs), *words)


def test_a_bad_preset_is_a_value_error_too(tmp_path):
    _refused(lambda: suite.load("track", task_kwargs={"preset": "feasable"}),
             "did you mean 'feasible'?")
    text = (Path(__file__).resolve().parents[1] / "hdfrms_mj" / "presets" / "feasible.toml")
    bad = tmp_path / "tiny.toml"
    bad.write_text(text.read_text().replace("link3_length_m = 6.0", "link3_length_m = 1e-9"))
    _refused(lambda: suite.load("reach", task_kwargs={"preset": str(bad)}),
             "link3_length_m = 1e-09 m is physically absurd")


def test_an_unknown_task_says_which_it_may_be():
    _refused(lambda: suite.load("trak"), "unknown task 'trak'", "did you mean 'track'?")


@pytest.fixture(scope="module")
def env():
    env = suite.load("reach", task_kwargs=SHORT)
    env.reset()
    return env


BAD_ACTIONS = {
    "nan": (np.array([np.nan, 0.0, 0.0]), ("holds nan at index 0", "finite")),
    "inf": ([0.0, 0.0, -np.inf], ("holds -inf at index 2",)),
    "four": (np.zeros(4), ("shape (4,)", "shape (3,)")),
    "two": ([0.5, 0.5], ("shape (2,)",)),
    "matrix": (np.zeros((1, 3)), ("shape (1, 3)",)),
    "text": ("abc", ("must be numbers",)),
    "object": ([object(), 0, 0], ("must be numbers",)),
}


@pytest.mark.parametrize("name", BAD_ACTIONS)
def test_a_bad_action_is_refused_before_the_step(name, env):
    action, words = BAD_ACTIONS[name]
    before = env.physics.data.time
    _refused(lambda: env.step(action), *words)
    assert env.physics.data.time == before  # nothing stepped
    env.step(np.zeros(3))  # and the episode goes on


def test_gymnasium_seeds_and_actions_are_refused():
    gymnasium = pytest.importorskip("gymnasium")
    g = gymnasium.make("hdfrms/Reach-v0", task_kwargs=SHORT)
    for seed in (-1, 2**40, 1.5):
        _refused(lambda seed=seed: g.reset(seed=seed), "seed")
    g.reset(seed=0)
    for name in ("nan", "four"):
        action, words = BAD_ACTIONS[name]
        _refused(lambda action=action: g.step(action), *words)
    g.close()


def test_the_vector_environment_refuses_bad_actions_and_seeds():
    gymnasium = pytest.importorskip("gymnasium")
    envs = gymnasium.make_vec("hdfrms/Reach-v0", num_envs=2, task_kwargs=SHORT, workers=0)
    try:
        envs.reset(seed=0)
        _refused(lambda: envs.step(np.zeros((3, 2))), "shape (3, 2)", "(2, 3)")
        _refused(lambda: envs.step(np.full((2, 3), np.nan)), "holds nan at index (0, 0)")
        _refused(lambda: envs.reset(seed=[0, -1]), "seed[1] = -1")
        _refused(lambda: envs.reset(seed=[0]), "1 seeds for 2 environments")
        envs.step(np.zeros((2, 3)))
    finally:
        envs.close()
