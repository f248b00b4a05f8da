"""A run that diverges says when and where in the fields of its DivergenceError (issue 25,
item 4): time_s, step, where, the state at that step and the log of the rows that ran, set
by every raiser (the plant step, the AMM plant, the closed loop, the sweep's cases), and the
sweep's row takes them from the fields, not from the message."""

import pickle

import numpy as np
import pytest

from hdfrms_mj.errors import DivergenceError
from hdfrms_mj.params import load_preset
from hdfrms_mj.plant.payload import PayloadSchedule
from hdfrms_mj.runs.closed_loop import ClosedLoop, RunConfig, Uncertainty, make_controller

# the paper's uncertainties at 1000 times their size (the largest scale a scenario takes): the
# valve-current offset drives a load pressure out of any physical range within 0.05 s
SCALE = 1000.0


def _diverge(fused: bool) -> tuple[DivergenceError, ClosedLoop]:
    cfg = RunConfig(load_preset("paper"), "paper", 10, PayloadSchedule.constant(300.0),
                    duration_s=0.1, uncertainty=Uncertainty(scale=SCALE), fused=fused)
    loop = ClosedLoop(cfg, make_controller("composite", cfg))
    with pytest.raises(DivergenceError) as info:
        loop.run()
    return info.value, loop


@pytest.fixture(scope="module")
def diverged():
    return {fused: _diverge(fused) for fused in (True, False)}


def test_the_closed_loops_divergence_has_its_fields_on_either_path(diverged):
    (fused, loop_f), (general, loop_g) = diverged[True], diverged[False]
    assert (loop_f.path, loop_g.path) == ("fused", "general")
    for exc in (fused, general):
        assert 0 < exc.time_s < 0.1 and exc.step == round(exc.time_s / 1e-4)
        assert f"t = {exc.time_s:.4f} s (step {exc.step})" in str(exc)
        assert exc.where in ("motor", "cylinder2", "cylinder3") and exc.where in str(exc)
        assert str(exc).endswith("(controller composite)")
        assert sorted(exc.state) == ["current", "force", "theta", "theta_dot"]
        assert all(len(v) == 3 for v in exc.state.values())
        # the log of the rows that ran: one every 10 steps up to the diverging step
        rows = exc.step // 10 + 1
        assert exc.log["t"].shape == (rows,) and exc.log["theta_ref"].shape == (rows, 3)
        assert not hasattr(exc, "row")
    # the same divergence on both paths, the same bits in the log (one log writer)
    assert str(fused) == str(general) and fused.fields() == general.fields()
    assert sorted(fused.log) == sorted(general.log)
    for key in fused.log:
        np.testing.assert_array_equal(fused.log[key], general.log[key], err_msg=key)


def test_the_fields_survive_pickling(diverged):
    """A Ray worker hands its errors back pickled."""
    exc = diverged[True][0]
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is DivergenceError and str(back) == str(exc)
    assert back.fields() == exc.fields() and back.log["t"].shape == exc.log["t"].shape


def test_the_sweeps_row_reads_the_fields():
    from hdfrms_mj.runs.results import configure, run_once
    from hdfrms_mj.sweep.runner import run_one
    from hdfrms_mj.sweep.scenario import RunSpec

    s = configure("uncertain-300kg", duration_s=0.1, uncertainty_scale=SCALE)
    row = run_one(RunSpec(run_id=0, values={}, repeat=0, scenario=s, preset_label="paper",
                          preset_toml=""))
    with pytest.raises(DivergenceError) as info:
        run_once(s)
    exc = info.value
    assert row["status"] == "diverged" and row["metrics"] is None
    assert row["message"] == str(exc)
    assert (row["diverged_at_s"], row["diverged_step"], row["diverged_where"],
            row["diverged_state"]) == (exc.time_s, exc.step, exc.where, exc.state)


def test_the_amm_plant_raises_with_its_fields():
    from hdfrms_mj.runs.amm_plant import AmmPlant

    plant = AmmPlant(load_preset("paper"), 10, PayloadSchedule.constant(0.0))
    plant.reset(np.array([0.0, 0.1, 0.2]))
    with pytest.raises(DivergenceError) as info:
        for _ in range(20000):
            plant.step(np.array([[100.0, 100.0, 100.0]]))
    exc = info.value
    assert exc.step == plant.steps and exc.time_s == pytest.approx(plant.steps * plant.dt)
    assert exc.where.startswith("joint ") and exc.where in str(exc)
    assert exc.state["current"] == [100.0, 100.0, 100.0] and exc.log is None


def test_every_raiser_gives_the_fields():
    """The fields are keyword arguments without defaults: a raiser cannot leave them out."""
    with pytest.raises(TypeError):
        DivergenceError("diverged")
    exc = DivergenceError("x", time_s=0.5, step=5000, where="motor",
                          state={"theta": [np.nan, 1.0, np.inf]})
    assert exc.state == {"theta": [None, 1.0, None]} and exc.log is None
    again = exc.again("y", log={"t": np.zeros(2)})
    assert str(again) == "y" and again.fields() == exc.fields() and again.log is not None
