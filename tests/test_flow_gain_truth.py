"""Where a plant error is set, the physical servo's flow-gain estimates are recorded beside
the true values (issue 26, item 2): metrics.json's ``servo_flow_gain``, the log's
``servo_flow_gain_true`` and ``hdfrms run``'s summary line."""

import json

import numpy as np
import pytest

from hdfrms_mj.cli import main
from hdfrms_mj.runs.execute import run_scenario
from hdfrms_mj.runs.scenarios import load_scenario

pytestmark = pytest.mark.xdist_group("servo_model_error")


def _physical(errors=None, duration_s=0.3):
    return load_scenario("nominal-600kg").with_overrides(
        fidelity="physical", preset="feasible", duration_s=duration_s,
        plant_errors=errors or {})


def test_one_valve_weak_the_true_ratio_is_that_valve_s_and_the_log_has_it():
    log, m = run_scenario(_physical({"cylinder2.discharge_coefficient": 0.85}))
    truth = m["servo_flow_gain"]
    assert truth["true"] == pytest.approx([1.0, 0.85, 1.0], abs=1e-12)
    assert truth["true_with_supply"] == pytest.approx([1.0, 0.85, 1.0], abs=1e-12)
    assert truth["estimate_end"] == log["servo_flow_gain"][-1].tolist()
    true = log["servo_flow_gain_true"]
    assert true.shape == log["servo_flow_gain"].shape
    assert np.all(true == np.array([1.0, 0.85, 1.0]))


def test_exact_model_records_no_truth():
    log, m = run_scenario(_physical())
    assert "servo_flow_gain" in log
    assert "servo_flow_gain" not in m and "servo_flow_gain_true" not in log


def test_hdfrms_run_prints_the_estimate_against_the_true_value(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "nominal-0kg", "--fidelity", "physical", "--preset", "feasible",
                 "--plant-error", "*.discharge_coefficient=0.85", "--duration", "0.3",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    line = next(t for t in text.splitlines() if t.startswith("servo flow-gain estimates"))
    assert line.endswith("true (plant's discharge coefficient over the designer's): "
                         "0.850 / 0.850 / 0.850")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["servo_flow_gain"]["true"] == pytest.approx([0.85] * 3)
    saved = np.load(out / "log.npz")
    assert np.all(saved["servo_flow_gain_true"] == 0.85)
