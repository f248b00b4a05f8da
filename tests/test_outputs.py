"""Output folders (issue 31): a command writes only into a new or empty folder, or with
``--overwrite``, after which the folder holds exactly the new files; the compile line of a cold
first run; what the plots and ``hdfrms learning`` say."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.cli import build_parser, main
from hdfrms_mj.errors import HdfrmsError

ROOT = Path(__file__).resolve().parents[1]
RUN_FILES = ["critic_weights.png", "currents.png", "log.npz", "metrics.json", "modal.png",
             "tracking.png"]


def _earlier_outputs(folder: Path) -> list[str]:
    """A folder as other commands left it: a video and a plot of another run, a rig's
    summary and a sweep's rows."""
    (folder / "runs").mkdir(parents=True)
    for name in ("video.mp4", "plants.png", "rig.json", "runs/run-000001.json"):
        (folder / name).write_text("an earlier run's")
    return sorted(os.listdir(folder))


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hdfrms: error: "), err
    return err


def test_a_run_into_another_commands_folder_is_refused_then_replaced(tmp_path, capsys):
    out = tmp_path / "out"
    before = _earlier_outputs(out)
    run = ["run", "nominal-0kg", "--duration", "0.05", "--out", str(out)]
    assert main(run) == 2
    err = _one_line_error(capsys)
    assert "is not empty" in err and "--overwrite" in err
    assert sorted(os.listdir(out)) == before  # refused before anything ran or was written
    assert main([*run, "--overwrite"]) == 0
    assert sorted(os.listdir(out)) == RUN_FILES  # exactly the new run's files
    printed = capsys.readouterr().out.splitlines()[-1]
    assert sorted(Path(p).name for p in printed.removeprefix("wrote ").split(", ")) == RUN_FILES


def test_the_api_save_refuses_a_folder_with_files_unless_overwrite(tmp_path):
    from hdfrms_mj import api

    result = api.run("nominal-0kg", duration_s=0.05)
    out = tmp_path / "out"
    _earlier_outputs(out)
    with pytest.raises(HdfrmsError, match=r"not empty .*overwrite=True"):
        result.save(out)
    with pytest.raises(HdfrmsError, match="not empty"):
        api.study("nominal-0kg", duration_s=0.05, out_dir=out)
    files = result.save(out, overwrite=True)
    assert sorted(os.listdir(out)) == sorted(p.name for p in files) == RUN_FILES
    assert sorted(p.name for p in result.save(tmp_path / "new")) == RUN_FILES  # a new folder


def _folder_options(parser) -> dict:
    """{command: its output-folder option}: --out of an output folder, --report."""
    sub = next(a for a in parser._actions if a.dest == "command")  # noqa: SLF001 (argparse lists options nowhere else)
    found = {}
    for name, p in sub.choices.items():
        for action in p._actions:  # noqa: SLF001 (argparse lists options nowhere else)
            if action.dest == "report" or (action.dest == "out" and "folder" in
                                            (action.help or "")):
                found[name] = action.option_strings[0]
    return found


def test_every_command_with_an_output_folder_takes_overwrite():
    from hdfrms_mj.arguments import OUTPUT_FOLDERS

    parser = build_parser()
    assert _folder_options(parser) == OUTPUT_FOLDERS
    for name in OUTPUT_FOLDERS:
        args = parser.parse_args([name, *{"run": ["x"], "rig": ["x"], "sweep": ["x"]}.get(
            name, []), *(["--out", "o"] if name not in ("validate",) else []), "--overwrite"])
        assert args.overwrite is True


@pytest.mark.parametrize("command", [
    ["learning", "--duration", "0.05"], ["learning", "--starts", "zero"],
    ["rig", str(ROOT / "examples" / "rig_boom.toml")], ["validate"], ["baselines", "--seeds", "1"],
    ["demo", "--duration", "0.05"], ["sweep", "segments"]])
def test_each_command_refuses_a_folder_with_files_before_its_work(tmp_path, capsys, command):
    if command[0] == "sweep":
        pytest.importorskip("ray")
    out = tmp_path / "out"
    before = _earlier_outputs(out)
    option = "--report" if command[0] == "validate" else "--out"
    started = time.perf_counter()
    assert main([*command, option, str(out)]) == 2
    assert time.perf_counter() - started < 20  # refused before the runs
    err = _one_line_error(capsys)
    assert "not empty" in err and "--overwrite" in err, err
    assert sorted(os.listdir(out)) == before


def test_overwrite_replaces_everything_or_nothing(tmp_path):
    from hdfrms_mj.outputs.files import output_folder, write_text

    out = tmp_path / "out"
    _earlier_outputs(out)
    with pytest.raises(RuntimeError), output_folder(out, ["a.txt"], overwrite=True) as folder:
        write_text(folder / "a.txt", "new")
        raise RuntimeError("the run fails")
    assert sorted(os.listdir(out)) == ["plants.png", "rig.json", "runs", "video.mp4"]
    with output_folder(out, ["a.txt", "rig.json"], overwrite=True) as folder:
        write_text(folder / "a.txt", "new")
        write_text(folder / "rig.json", "new")
        assert (folder / "video.mp4").exists()  # the earlier files go at the end
    assert sorted(os.listdir(out)) == ["a.txt", "rig.json"]
    assert (out / "rig.json").read_text() == "new"


def test_overwrite_refuses_the_working_folder_and_a_checkout(tmp_path, monkeypatch):
    from hdfrms_mj.outputs.files import check_output_dir

    (tmp_path / "x").write_text("mine")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(HdfrmsError, match="working folder"):
        check_output_dir(".", overwrite=True)
    with pytest.raises(HdfrmsError, match="git checkout"):
        check_output_dir(ROOT, overwrite=True)


def test_the_demo_replaces_only_its_own_default_folder(tmp_path, monkeypatch, capsys):
    from hdfrms_mj.outputs.files import own_folder
    from hdfrms_mj.runs.results import run_file_names

    monkeypatch.chdir(tmp_path)
    names = run_file_names(True, ["currents_sat_vs_sgn.png"])
    demo = tmp_path / "videos" / "demo"
    demo.mkdir(parents=True)
    for name in names:
        (demo / name).write_text("a previous demo's")
    assert own_folder("videos/demo", "videos/demo", names)
    assert not own_folder(tmp_path / "elsewhere", "videos/demo", names)
    (demo / "plants.png").write_text("another run's")  # not a file the demo writes
    assert not own_folder("videos/demo", "videos/demo", names)
    assert main(["demo", "--duration", "0.05"]) == 2
    assert "--overwrite" in _one_line_error(capsys)


@pytest.mark.xdist_group("ray")
def test_sweep_overwrite_and_resume_exclude_each_other(tmp_path, capsys):
    pytest.importorskip("ray")
    out = tmp_path / "out"
    _earlier_outputs(out)
    assert main(["sweep", "segments", "--out", str(out), "--resume", "--overwrite"]) == 2
    assert "give one of them" in _one_line_error(capsys)


def _cpu_seconds(pid: int) -> float:
    """User and system CPU time of process ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_a_cold_first_run_says_it_compiles_within_a_second(tmp_path):
    """An empty numba cache (NUMBA_CACHE_DIR): the compiling line comes first, within 1 s
    of the command's start (the process is stopped there: the compile is not waited for).
    On a machine loaded beyond its cores the wall time says little: there the bound is on
    the CPU time the command took to get there."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), MUJOCO_GL="egl")
    loaded = os.getloadavg()[0] > (os.cpu_count() or 1)
    started = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "hdfrms_mj.cli", "run", "nominal-0kg",
                             "--duration", "0.05", "--out", str(tmp_path / "out")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path)
    try:
        line = proc.stderr.readline()
        elapsed = time.monotonic() - started
        cpu = _cpu_seconds(proc.pid)
    finally:
        proc.kill()
        proc.wait()
    assert line.startswith("compiling the simulation's kernels (numba)"), line
    assert str(tmp_path / "cache") in line
    assert cpu < 0.5, f"the compiling line came after {cpu:.2f} s of CPU"
    assert loaded or elapsed < 1.0, f"the compiling line came after {elapsed:.2f} s"


def test_a_bar_times_the_run_from_when_the_kernels_are_ready():
    from numba import njit

    from hdfrms_mj.outputs.progress import ProgressBars, announce_compiles, kernels_ready_at

    announce_compiles()
    with ProgressBars() as bars:
        bars("run", 0.0, 10.0)
        started = bars.bar.start_t

        @njit  # a compile now, after the bar started
        def kernel(x):
            return x + 1

        time.sleep(0.2)
        kernel(1)
        bars("run", 1.0, 10.0)
        assert kernels_ready_at() > started + 0.1
        assert bars.bar.start_t == kernels_ready_at()


def test_the_plots_say_what_they_show():
    from hdfrms_mj.outputs.plots import switching_title, weights_title

    w = np.ones((5, 8))
    assert "frozen in this run (they stay at their start)" in weights_title(w)
    w[-1, 4] += 3e-7  # the demo's: the paper's gradient law barely moves them
    assert "frozen in this run (they move by at most 3.0e-07" in weights_title(w)
    assert "no ADP critic" in weights_title(np.zeros((5, 8)))
    w[:, 2:] = np.arange(5)[:, None]
    assert weights_title(w).endswith("learning online (w1, w2 frozen)")
    t = np.arange(2000) * 1e-3
    smooth = np.sin(t)[:, None] * np.ones(3)
    chatter = smooth + 0.1 * np.sign(np.sin(1000 * t))[:, None]
    sat = smooth.copy()
    sat[:, 2] = chatter[:, 2]
    chatter[:, 0] = smooth[:, 0] + 1e-4 * np.sign(np.sin(1000 * t))  # too small to count
    sat[:, 0] = chatter[:, 0]
    title = switching_title({"current": sat}, {"current": chatter})
    assert "\njoint 3: sat chatters too" in title, title


def test_learning_prints_a_summary_and_its_files():
    from hdfrms_mj.outputs.reports import learning_text

    study = {"scenario": "adp-learning", "payload_kg": 0.0, "units": [False] * 2 + [True] * 6,
             "metrics": {"learning": {"weight_error_start": 0.8, "weight_error_end": 3.6e-5,
                                      "converged": True, "residual_to_cost_last_5s": 1e-3,
                                      "tracking_rms_last_5s_rad": [1e-4, 2e-4, 3e-4]},
                         "frozen": {"diverged": "diverged at 1 s"}}}
    text = learning_text(study).splitlines()
    assert len(text) == 3 and "w1, w2 stay frozen" in text[0]
    assert "0.800 -> 3.60e-05" in text[1] and "diverged at 1 s" in text[2]
