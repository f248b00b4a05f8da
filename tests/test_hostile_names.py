"""A typo in a name gives the list and a "did you mean ...?" (issue 31, the smaller list);
table4's columns say what they hold."""

from __future__ import annotations

from pathlib import Path

import pytest

from hdfrms_mj import inputs
from hdfrms_mj.cli import main

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv,hint", [
    (["run", "nominal-300kgg"], "did you mean 'nominal-300kg'?"),
    (["run", "uncertian-600kg"], "did you mean 'uncertain-600kg'?"),
    (["run", "nominal-0kg", "--preset", "feasable"], "did you mean 'feasible'?"),
    (["run", "nominal-0kg", "--controller", "compositee"], "did you mean 'composite'?"),
    (["run", "nominal-0kg", "--fidelity", "phisical"], "did you mean 'physical'?"),
    (["feasibility", "--preset", "papr"], "did you mean 'paper'?"),
    (["table4", "--fidelity", "papper"], "did you mean 'paper'?"),
])
def test_a_typo_in_a_name_gives_the_list_and_a_suggestion(argv, hint, tmp_path, capsys):
    code = main([*argv, *(["--out", str(tmp_path / "o")] if argv[0] == "run" else [])])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1, err
    assert hint in err[0], err[0]
    assert err[0].count(f"{hint.split(chr(39))[1]}") >= 2, err[0]  # in the list too
    assert not (tmp_path / "o").exists()


def test_a_name_close_to_nothing_gets_no_suggestion(tmp_path, capsys):
    assert main(["run", "xyzzy", "--out", str(tmp_path / "o")]) != 0
    err = capsys.readouterr().err
    assert "unknown scenario 'xyzzy'" in err and "did you mean" not in err


def test_a_typo_in_a_preset_key_is_suggested(tmp_path, capsys):
    text = (REPO / "hdfrms_mj" / "presets" / "paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("supply_pa = ", "suply_pa = ", 1))
    assert main(["feasibility", "--preset", str(bad)]) != 0
    assert "unknown key 'suply_pa'; did you mean 'supply_pa'?" in capsys.readouterr().err


def test_did_you_mean_escapes_what_it_prints():
    assert inputs.did_you_mean("abc\x1b", ["abc\x1b[31m"]) == "; did you mean 'abc\\x1b[31m'?"
    assert inputs.did_you_mean("", ["paper"]) == ""
    assert inputs.choice_hint("unrelated") == "unrelated"


def test_table4_columns_have_joint_headers_and_say_what_a_cell_holds():
    from hdfrms_mj import api
    from hdfrms_mj.outputs.reports import table4_text
    from hdfrms_mj.runs.metrics import PAPER_TABLE4, TABLE4_CASES

    fake = {k: [1e-3, 2e-3, 3e-3] for k in ("rmse", "ise", "iae", "rmse_steady",
                                             "ise_steady", "iae_steady", "settling_time_s")}
    lines = table4_text(api.Table4(TABLE4_CASES, {c: fake for c in TABLE4_CASES},
                                   PAPER_TABLE4).as_dict()).splitlines()
    head = next(i for i, line in enumerate(lines) if "joint 1" in line)
    row = next(line for line in lines if line.startswith("  RMSE"))
    for j in range(3):  # each header ends where its column of cells ends
        end = lines[head].index(f"joint {j + 1}") + len("joint 1")
        assert row[end - 1] == ")" and lines[head + 1][end - 1] == ")", (lines[head], row)
    assert lines[head + 1].split() == ["whole|from", "3", "s", "(paper)"] * 3
