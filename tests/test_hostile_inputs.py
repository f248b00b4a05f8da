"""Hostile inputs against every command (issue 16): each ends with a non-zero exit status,
exactly one line on stderr, no traceback, nothing created or changed in the output locations
and special files (/dev/null, FIFOs, symlinks) untouched.

Most cases call :func:`hdfrms_mj.cli.main` in-process; those that could hang (named pipes,
/dev/zero) run the console entry point in a subprocess with a timeout.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.cli import main

pytestmark = pytest.mark.xdist_group("hostile_inputs")  # module fixtures once

REPO = Path(__file__).resolve().parents[1]
LONG = "x" * 5000
OK_SCENARIO = (REPO / "hdfrms_mj" / "scenarios" / "nominal-0kg.toml").read_text()
OK_PRESET = (REPO / "hdfrms_mj" / "presets" / "paper.toml").read_text()
RIG = (REPO / "examples" / "rig_boom.toml").read_text()


# -- the checks every case makes -------------------------------------------------------------

def _snapshot(root: Path) -> dict:
    """Every entry under ``root`` (not following links): type, size, mtime, inode."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath, name)
            st = os.lstat(p)
            out[str(p.relative_to(root))] = (stat.S_IFMT(st.st_mode), st.st_size,
                                             st.st_mtime_ns, st.st_ino)
    return out


def _special_stats() -> dict:
    return {p: (lambda st: (st.st_mode, st.st_rdev, st.st_ino))(os.lstat(p))
            for p in ("/dev/null", "/dev/zero", "/dev/stdout")}


def _assert_one_line_refusal(code, err: str, before: dict, after: dict, specials: dict):
    lines = err.strip().splitlines()
    assert code != 0, err
    assert len(lines) == 1, err
    assert "Traceback" not in err and "\x1b" not in err, err
    assert lines[0].startswith("hdfrms: error: "), err
    assert after == before, "files created or changed in the output locations"
    assert _special_stats() == specials, "a special file was touched"


def _refused(argv, tmp, capsys):
    """Run ``hdfrms argv`` in-process in ``tmp``; assert the one-line refusal."""
    before, specials = _snapshot(tmp), _special_stats()
    old = os.getcwd()
    os.chdir(tmp)
    try:
        code = main([a.format(tmp=tmp) for a in argv])
    finally:
        os.chdir(old)
    err = capsys.readouterr().err
    _assert_one_line_refusal(code, err, before, _snapshot(tmp), specials)
    return err


def _refused_subprocess(argv, tmp, timeout=90):
    """The console entry point in a subprocess (a case that could hang)."""
    before, specials = _snapshot(tmp), _special_stats()
    env = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": "egl"}
    proc = subprocess.run([sys.executable, "-m", "hdfrms_mj.cli",
                           *(a.format(tmp=tmp) for a in argv)], cwd=tmp, env=env,
                          capture_output=True, text=True, timeout=timeout)
    _assert_one_line_refusal(proc.returncode, proc.stderr, before, _snapshot(tmp), specials)
    return proc.stderr


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder of hostile input files, and a real short run's log (made once)."""
    from hdfrms_mj import api
    from hdfrms_mj.outputs.run_log import save_run_log

    d = tmp_path_factory.mktemp("inputs")
    log = api.run("nominal-0kg", duration_s=0.05).log
    save_run_log(d / "log.npz", log, "nominal-0kg")
    no_front = {**log, "model_xml": str(log["model_xml"]).replace('name="front"',
                                                                  'name="elsewhere"')}
    save_run_log(d / "nofront.npz", no_front, "nominal-0kg")
    np.save(d / "plain.npy", np.zeros(10))
    os.replace(d / "plain.npy", d / "plain.npz")
    (d / "text.npz").write_text("not an archive")
    (d / "empty.npz").write_bytes(b"")
    for kind, text in (("scenario", OK_SCENARIO), ("preset", OK_PRESET), ("rig", RIG)):
        (d / f"{kind}-utf16.toml").write_text(text, encoding="utf-16")
        (d / f"{kind}-latin1.toml").write_bytes(text.encode() + "# caf\xe9\n".encode("latin-1"))
        (d / f"{kind}-binary.toml").write_bytes(bytes(range(256)) * 4)
        (d / f"{kind}-deep.toml").write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
        (d / f"{kind}-inline.toml").write_text("x = " + "{a = " * 5000 + "1" + "}" * 5000)
        (d / f"{kind}-big.toml").write_text("# " + "x" * (2 << 20) + "\n")
        os.mkfifo(d / f"{kind}-fifo.toml")
    (d / "scenario-1e400.toml").write_text(OK_SCENARIO.replace("seed = ", "seed = 1e400 #"))
    big = "1" + "0" * 400
    (d / "scenario-hugeint.toml").write_text(OK_SCENARIO.replace("seed = ", f"seed = {big} #"))
    (d / "scenario-bigseg.toml").write_text(
        OK_SCENARIO.replace("segments = ", "segments = 1000000 #"))
    (d / "scenario-esc.toml").write_text(
        OK_SCENARIO.replace('name = "', 'name = "\\u001b[2J\\u001b[31m', 1))
    (d / "preset-esc.toml").write_text(
        OK_PRESET.replace('name = "', 'name = "\\u001b]0;owned\\u0007', 1)
        if 'name = "' in OK_PRESET else 'name = "\\u001b[31m"\n' + OK_PRESET)
    (d / "preset-1e400.toml").write_text(OK_PRESET.replace("supply_pa = ", "supply_pa = 1e400 #"))
    (d / "preset-hugeint.toml").write_text(
        OK_PRESET.replace("supply_pa = ", f"supply_pa = {big} #"))
    (d / "rig-dt.toml").write_text(RIG.replace("dt_s = ", "dt_s = 1e-300 #"))
    (d / "rig-long.toml").write_text(RIG.replace("duration_s = ", "duration_s = 1e308 #"))
    (d / "folder.toml").mkdir()
    return d


def _out(tmp_path):
    """The output location of a case: a folder with one regular file and a FIFO."""
    (tmp_path / "existing.json").write_text("{}\n")
    (tmp_path / "adir").mkdir()
    os.mkfifo(tmp_path / "pipe.json")
    os.symlink(tmp_path / "existing.json", tmp_path / "link.json")
    os.symlink(tmp_path / "existing.json", tmp_path / "link.xml")
    return tmp_path


# -- 1. numbers: commands x bad values -------------------------------------------------------

RUN = ["run", "nominal-0kg", "--out", "{tmp}/o"]
NUMBER_CASES = (
    [(["bench", "--steps", v]) for v in ("abc", "1.5", "0", "-5", "1e400", "", "nan",
                                          "10000001", "9" * 5000, "0x10")]
    + [RUN + ["--duration", v] for v in ("1e308", "0", "-1", "nan", "inf", "abc", "", "3601")]
    + [RUN + ["--seed", v] for v in ("-1", "1.5", "abc", "1e400", str(2**64), "")]
    + [RUN + ["--segments", v] for v in ("3000", "1000000", "0", "-1", "1.5", "")]
    + [RUN + ["--payload", v] for v in ("1e300", "-1", "nan", "inf", "abc", "2001", "")]
    + [RUN + ["--exaggeration", v] for v in ("nan", "inf", "0", "-1", "abc", "1e400")]
    + [["model", "--xml", "{tmp}/a.xml", "--segments", v] for v in ("3000", "1000000", "0")]
    + [["model", "--xml", "{tmp}/a.xml", "--payload", v] for v in ("1e308", "1e300", "-1",
                                                                    "nan")]
    + [["feasibility", "--payload", v] for v in ("1e300", "-1", "nan")]
    + [["demo", "--out", "{tmp}/d", "--exaggeration", v] for v in ("nan", "-2")]
    + [["rig", str(REPO / "examples" / "rig_boom.toml"), "--out", "{tmp}/r", "--dt", v]
       for v in ("0", "-1", "nan", "1e-300")]
    + [["view", "log.npz", "--port", v] for v in ("-1", "70000", "abc")]
    + [RUN + [opt, ""] for opt in ("--controller", "--preset", "--plant", "--fidelity")]
    + [RUN + ["--controller", "\x1b[31mpid"]]
)


@pytest.mark.parametrize("argv", NUMBER_CASES, ids=lambda a: " ".join(a)[:60])
def test_a_bad_value_is_refused_in_one_line(argv, tmp_path, capsys):
    _refused(argv, _out(tmp_path), capsys)


# -- 2. output files: every writing option x every bad target --------------------------------

FILE_OPTIONS = [
    (["table4", "--json"], ".json"),
    (["bench", "--json"], ".json"),
    (["feasibility", "--json"], ".json"),
    (["validate", "--json"], ".json"),
    (["model", "--xml"], ".xml"),
]
BAD_TARGETS = {
    "folder": "{tmp}/adir",
    "empty": "",
    "long name": "{tmp}/" + LONG,
    "missing folder": "{tmp}/nowhere/x",
    "fifo": "{tmp}/pipe.json",
    "symlink": "{tmp}/link",
    "dev-null": "/dev/null",
    "dev-stdout": "/dev/stdout",
    "wrong suffix": "{tmp}/out.txt",
}


def _target(name, suffix):
    target = BAD_TARGETS[name]
    if name in ("missing folder", "symlink"):
        target += suffix
    return target


@pytest.mark.parametrize("target", BAD_TARGETS)
@pytest.mark.parametrize("option,suffix", FILE_OPTIONS, ids=lambda o: " ".join(o)
                         if isinstance(o, list) else o)
def test_a_bad_output_file_is_refused_before_any_work(option, suffix, target, tmp_path,
                                                      capsys):
    _refused(option + [_target(target, suffix)], _out(tmp_path), capsys)


RENDER_TARGETS = ["{tmp}/adir", "", "{tmp}/" + LONG + ".mp4", "{tmp}/pipe.json", "/dev/null",
                  "{tmp}/v.avi", "{tmp}/nowhere/v.mp4", "/dev/stdout"]


@pytest.mark.parametrize("target", RENDER_TARGETS, ids=range(len(RENDER_TARGETS)))
def test_render_refuses_a_bad_video_target(target, files, tmp_path, capsys):
    _refused(["render", str(files / "log.npz"), "--out", target], _out(tmp_path), capsys)


# -- 3. output folders: run and rig check every file they will write first -------------------

def _blocked(tmp, kind, name):
    folder = tmp / "o"
    folder.mkdir()
    if kind == "folder":
        (folder / name).mkdir()
    elif kind == "fifo":
        os.mkfifo(folder / name)
    else:
        os.symlink(tmp / "existing.json", folder / name)


RUN_BLOCKERS = [(k, n) for k in ("folder", "fifo", "symlink")
                for n in ("metrics.json", "log.npz", "tracking.png")]


@pytest.mark.parametrize("kind,name", RUN_BLOCKERS)
def test_run_refuses_an_output_folder_with_a_blocked_file_before_running(kind, name, tmp_path,
                                                                          capsys):
    tmp = _out(tmp_path)
    _blocked(tmp, kind, name)
    err = _refused(RUN, tmp, capsys)
    assert name in err


@pytest.mark.parametrize("kind,name", [("folder", "rig.json"), ("fifo", "rig.npz"),
                                       ("symlink", "rig.png")])
def test_rig_refuses_an_output_folder_with_a_blocked_file(kind, name, tmp_path, capsys):
    tmp = _out(tmp_path)
    _blocked(tmp, kind, name)
    _refused(["rig", str(REPO / "examples" / "rig_boom.toml"), "--out", "{tmp}/o"], tmp,
             capsys)


@pytest.mark.parametrize("out", ["", "{tmp}/existing.json", "{tmp}/" + LONG,
                                 "{tmp}/existing.json/sub"])
@pytest.mark.parametrize("command", [RUN[:2], ["rig", str(REPO / "examples" / "rig_boom.toml")],
                                     ["demo"]], ids=["run", "rig", "demo"])
def test_a_bad_output_folder_is_refused(command, out, tmp_path, capsys):
    _refused(command + ["--out", out], _out(tmp_path), capsys)


# -- 4. input files: encodings, nesting, huge numbers, special files -------------------------

BAD_FILES = ["utf16", "latin1", "binary", "deep", "inline", "big"]


@pytest.mark.parametrize("bad", BAD_FILES)
@pytest.mark.parametrize("command", [
    ["run", "{files}/scenario-{bad}.toml", "--out", "{tmp}/o"],
    ["model", "--preset", "{files}/preset-{bad}.toml", "--xml", "{tmp}/a.xml"],
    ["feasibility", "--preset", "{files}/preset-{bad}.toml"],
    ["rig", "{files}/rig-{bad}.toml", "--out", "{tmp}/o"],
], ids=["scenario", "model preset", "feasibility preset", "rig"])
def test_a_bad_input_file_is_refused_in_one_line(command, bad, files, tmp_path, capsys):
    argv = [a.replace("{files}", str(files)).replace("{bad}", bad) for a in command]
    _refused(argv, _out(tmp_path), capsys)


@pytest.mark.parametrize("name", ["scenario-1e400", "scenario-hugeint", "scenario-bigseg",
                                  "scenario-esc", "folder"])
def test_a_bad_scenario_value_is_refused(name, files, tmp_path, capsys):
    _refused(["run", str(files / f"{name}.toml"), "--out", "{tmp}/o"], _out(tmp_path), capsys)


@pytest.mark.parametrize("name", ["preset-1e400", "preset-hugeint", "preset-esc", "folder"])
def test_a_bad_preset_value_is_refused(name, files, tmp_path, capsys):
    _refused(["model", "--preset", str(files / f"{name}.toml"), "--xml", "{tmp}/a.xml"],
             _out(tmp_path), capsys)


@pytest.mark.parametrize("name", ["rig-dt", "rig-long"])
def test_a_rig_file_with_an_absurd_step_count_is_refused(name, files, tmp_path, capsys):
    _refused(["rig", str(files / f"{name}.toml"), "--out", "{tmp}/o"], _out(tmp_path), capsys)


@pytest.mark.parametrize("preset", ["\x1b[2J\x1b[31mred", "\x9b31m", "a\nb", LONG])
def test_a_preset_name_never_reaches_the_terminal_raw(preset, tmp_path, capsys):
    err = _refused(["feasibility", "--preset", preset], _out(tmp_path), capsys)
    assert "\x1b" not in err and "\x9b" not in err


@pytest.mark.parametrize("log", ["plain.npz", "text.npz", "empty.npz", "nofront.npz",
                                 "missing.npz", "folder.toml"])
def test_render_refuses_a_bad_log(log, files, tmp_path, capsys):
    _refused(["render", str(files / log), "--out", "{tmp}/v.mp4"], _out(tmp_path), capsys)


def test_view_refuses_an_empty_host(files, tmp_path, capsys):
    _refused(["view", str(files / "log.npz"), "--host", "", "--no-browser"], _out(tmp_path),
             capsys)


# -- 5. what could hang: named pipes and /dev/zero, through the console script ---------------

HANGERS = [
    ["model", "--preset", "{files}/preset-fifo.toml", "--xml", "{tmp}/a.xml"],
    ["model", "--preset", "/dev/zero", "--xml", "{tmp}/a.xml"],
    ["feasibility", "--preset", "/dev/zero"],
    ["run", "{files}/scenario-fifo.toml", "--out", "{tmp}/o"],
    ["run", "/dev/zero", "--out", "{tmp}/o"],
    ["run", "nominal-0kg", "--preset", "{files}/preset-fifo.toml", "--out", "{tmp}/o"],
    ["rig", "{files}/rig-fifo.toml", "--out", "{tmp}/o"],
    ["render", "/dev/zero", "--out", "{tmp}/v.mp4"],
    ["model", "--xml", "/dev/null"],
    ["table4", "--json", "/dev/null"],
]


@pytest.mark.slow
@pytest.mark.parametrize("argv", HANGERS, ids=lambda a: " ".join(a)[:50])
def test_what_could_hang_ends_in_one_line(argv, files, tmp_path):
    _refused_subprocess([a.replace("{files}", str(files)) for a in argv], _out(tmp_path))


def test_the_pid_baseline_on_the_paper_preset_points_to_the_feasible_one(tmp_path, capsys):
    err = _refused(RUN + ["--controller", "pid"], _out(tmp_path), capsys)
    assert "--preset feasible --fidelity physical" in err
