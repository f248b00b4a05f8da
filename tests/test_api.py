"""The Python API does what the command line does, with the same results (issue 13, item 5)."""

import json

import numpy as np
import pytest

from hdfrms_mj import api
from hdfrms_mj.cli import main
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.runs import run_log_schema as schema

CLOCK = {"wall_time_s"}  # wall-clock times: the only entries two identical runs differ in


def _without_clock(metrics):
    out = {k: v for k, v in metrics.items() if k not in CLOCK}
    for k, v in out.items():
        if isinstance(v, dict):
            out[k] = _without_clock(v)
    return out


@pytest.mark.slow
def test_run_gives_the_log_and_metrics_the_cli_writes(tmp_path):
    assert main(["run", "nominal-300kg", "--duration", "0.3", "--payload", "450", "--out",
                 str(tmp_path / "cli")]) == 0
    result = api.run("nominal-300kg", duration_s=0.3, payload_kg=450.0)
    saved = np.load(tmp_path / "cli" / "log.npz")
    for key in schema.series_keys("paper"):
        np.testing.assert_array_equal(saved[key], result.log[key], err_msg=key)
    cli_metrics = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert _without_clock(cli_metrics) == _without_clock(result.metrics)
    assert result.metrics["payload"] == 450.0 and result.log["steps"] == 3000
    files = result.save(tmp_path / "api")
    assert sorted(p.name for p in files) == sorted(p.name for p in (tmp_path / "cli").iterdir())


@pytest.mark.slow
def test_study_makes_every_comparison_the_cli_makes(tmp_path):
    argv = ["run", "compare-450kg", "--duration", "0.3", "--compare-amm",
            "--compare-switching", "--out", str(tmp_path / "cli")]
    assert main(argv) == 0
    seen = []
    result = api.study("compare-450kg", duration_s=0.3, compare_amm=True,
                       compare_switching=True, out_dir=tmp_path / "api",
                       progress=lambda label, t, total: seen.append((label, t, total)))
    cli = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    ours = json.loads((tmp_path / "api" / "metrics.json").read_text())
    assert _without_clock(cli) == _without_clock(ours)
    assert [c.name for c in result.comparisons] == ["amm_plant", "comparator",
                                                    "high_frequency_current_a"]
    assert [s for s in seen if s[1] == 0.0] == [("compare-450kg", 0.0, 0.3),
                                                ("AMM plant", 0.0, 0.3), ("asmc", 0.0, 0.3),
                                                ("sgn", 0.0, 0.3)]
    assert all(p.exists() for p in result.files)
    assert {p.name for p in result.files} == {p.name for p in (tmp_path / "cli").iterdir()}
    # one comparison by itself gives the same entry
    alone = api.compare_switching(api.run("compare-450kg", duration_s=0.3))
    assert alone.metrics == ours["high_frequency_current_a"]


def test_bad_requests_fail_before_anything_runs_or_is_written(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(HdfrmsError, match="paper-fidelity hydraulics only"):
        api.study("nominal-0kg", fidelity="physical", compare_amm=True, out_dir=out)
    with pytest.raises(HdfrmsError, match="drop --plant amm"):
        api.study("nominal-0kg", plant="amm", compare_amm=True, out_dir=out)
    with pytest.raises(HdfrmsError, match="plant 'exudyn' must be mujoco or amm"):
        api.run("nominal-0kg", plant="exudyn")
    with pytest.raises(HdfrmsError, match="segments = 1.5 must be an integer"):
        api.run("nominal-0kg", segments=1.5)
    with pytest.raises(HdfrmsError, match="duration_s = -1 s must be above 0 and at most 3600 s"):
        api.run("nominal-0kg", duration_s=-1)
    with pytest.raises(HdfrmsError, match="unknown controller 'magic'"):
        api.run("nominal-0kg", controller="magic")
    with pytest.raises(HdfrmsError, match="neither a shipped"):
        api.configure("nominal-0kg", preset="nothere")
    with pytest.raises(HdfrmsError, match="has no comparator"):
        api.compare_controllers("nominal-0kg", duration_s=0.1)
    assert not out.exists()


@pytest.mark.slow
def test_render_and_load_log_take_a_result_or_a_file(tmp_path):
    from hdfrms_mj.outputs.video import read_video

    result = api.run("nominal-600kg", duration_s=0.2)
    result.save(tmp_path)
    assert api.render(result, tmp_path / "a.mp4") == 7  # 30 frames per s over 0.2 s, and t=0
    assert api.render(tmp_path / "log.npz", tmp_path / "b.mp4", exaggeration=20.0) == 7
    a, b = read_video(tmp_path / "a.mp4"), read_video(tmp_path / "b.mp4")
    assert a.shape == b.shape == (7, 360, 640, 3)
    assert np.abs(a[-1].astype(int) - b[-1]).mean() > 0.1  # 20 x the bending shows
    log = api.load_log(tmp_path / "log.npz")
    np.testing.assert_array_equal(log["qpos"], result.log["qpos"])
    with pytest.raises(HdfrmsError, match="qpos has shape"):
        api.render({**result.log, "qpos": result.log["qpos"][:-1]}, tmp_path / "c.mp4")
    assert not (tmp_path / "c.mp4").exists()


def test_scenarios_and_table4_layout():
    shipped = api.scenarios()
    assert {"nominal-0kg", "compare-450kg", "payload-drop-2s"} <= set(shipped)
    assert shipped["compare-450kg"].comparator == "asmc"
    from hdfrms_mj.outputs.reports import table4_text
    from hdfrms_mj.runs.metrics import PAPER_TABLE4, TABLE4_CASES

    fake = {k: [1e-3, 2e-3, 3e-3] for k in ("rmse", "ise", "iae", "rmse_steady",
                                             "ise_steady", "iae_steady", "settling_time_s")}
    table = api.Table4(TABLE4_CASES, {c: fake for c in TABLE4_CASES}, PAPER_TABLE4)
    text = table4_text(table.as_dict())
    assert "1.00e-03|1.00e-03 (1.29e-03)" in text  # joint 1, no payload: ours | (paper's)
    assert max(len(line) for line in text.splitlines()) < 100
    assert "(H11)." in text and "window from 3 s" in text  # why the whole run is 18-50x
    assert list(table.as_dict()) == ["cases", "paper", "ours", "definitions"]


def test_paper_fidelity_says_once_that_it_has_no_pressure_limit():
    from hdfrms_mj.outputs.reports import metrics_text

    rows = ("rmse", "ise", "iae", "rmse_steady", "ise_steady", "iae_steady",
            "settling_time_s", "current_rms_a", "peak_current_a")
    metrics = {k: [1e-3] * 3 for k in rows} | {
        "peak_load_pressure_pa": [3.2e9, 1e6, 1e6], "max_tip_deflection_m": 0.01,
        "steps": 10, "wall_time_s": 0.1}
    paper = metrics_text(metrics, "paper").splitlines()
    assert [line for line in paper if "GPa" in line] == [
        "note: peak load pressure 3.2 GPa: paper fidelity has no pressure limit (no relief "
        "valves); --fidelity physical has them"]
    metrics["peak_load_pressure_pa"] = [2e7] * 3  # 20 MPa: a real supply, nothing to say
    assert "GPa" not in metrics_text(metrics, "paper")
