"""Run logs as untrusted data (issue 16, item 2): hostile models and archives.

Each is fed to ``load_run_log`` (one HdfrmsError line, printable ASCII, naming the file and
what is over) and a sample to the commands that read logs (``hdfrms view``, ``hdfrms
render``): exit 2, exactly one stderr line, no traceback, no server, no video.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.outputs.run_log import load_run_log

pytestmark = pytest.mark.xdist_group("untrusted_logs")  # module fixtures once

HDFRMS = [sys.executable, "-m", "hdfrms_mj.cli"]


# -- the model -----------------------------------------------------

HOSTILE_MODELS = {
    "include": ('<mujoco><include file="/abs/x.xml"/></mujoco>', "has an <include>"),
    "texture-file": ('<mujoco><asset><texture name="photo" type="2d" file="/etc/hostname"/>'
                     "</asset></mujoco>", "with file="),
    "skybox-face-file": ('<mujoco><asset><texture type="skybox" fileright="/etc/hostname"/>'
                         "</asset></mujoco>", "with fileright="),
    "mesh-file": ('<mujoco><asset><mesh name="m" file="/etc/hostname"/></asset></mujoco>',
                  "with file="),
    "huge-texture": ('<mujoco><asset><texture name="big" type="2d" builtin="checker" '
                     'width="60000" height="60000"/></asset></mujoco>', "is over a limit"),
    "huge-skybox": ('<mujoco><asset><texture name="sky" type="skybox" builtin="checker" '
                    'width="9000" height="1"/></asset></mujoco>', "9000 x 9000 x 6"),
    "entity-bomb": ('<?xml version="1.0"?><!DOCTYPE m [<!ENTITY a "aaaaaaaaaa">'
                    + "".join(f'<!ENTITY {c} "{("&" + p + ";") * 10}">'
                              for p, c in zip("abcdefgh", "bcdefghi", strict=True))
                    + ']><mujoco model="&i;"/>', "DOCTYPE"),
    "replicate": ('<mujoco><worldbody><replicate count="100000"><geom size="1"/></replicate>'
                  "</worldbody></mujoco>", "<replicate>"),
    "plugin": ('<mujoco><extension><plugin plugin="mujoco.elasticity.cable"/></extension>'
               "</mujoco>", "<extension>"),
    "memory": ('<mujoco><size memory="64G"/></mujoco>', "<size> memory"),
    "njmax": ('<mujoco><size njmax="1000000000"/></mujoco>', "njmax"),
    "bodies": ("<mujoco><worldbody>" + '<body><geom size="1"/></body>' * 6000
               + "</worldbody></mujoco>", "bodies 6000"),
    "offscreen": ('<mujoco><visual><global offwidth="100000"/></visual></mujoco>', "offwidth"),
    "escape-codes": ('<mujoco><worldbody><flexcomp name="\u202e\u009b31m"/></worldbody>'
                     "</mujoco>", "\\u202e\\x9b31m"),
}


def _log_with(run_log: Path, path: Path, **changes) -> Path:
    log = dict(np.load(run_log))
    log.update(changes)
    np.savez(path, **log)
    return path


def _refusal(path) -> str:
    with pytest.raises(HdfrmsError) as info:
        load_run_log(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert message.isprintable() and message.isascii()  # nothing reaches the terminal raw
    return message


@pytest.mark.parametrize("kind", HOSTILE_MODELS)
def test_a_hostile_model_in_a_log_is_refused_in_one_line(run_log, tmp_path, kind):
    xml, expected = HOSTILE_MODELS[kind]
    path = _log_with(run_log, tmp_path / "log.npz", model_xml=np.array(xml))
    assert expected in _refusal(path)


def test_the_arm_model_compiles_to_the_same_model_through_the_safe_compiler(run_log):
    import mujoco

    def mjb(model) -> bytes:
        buffer = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
        mujoco.mj_saveModel(model, None, buffer)
        return buffer.tobytes()

    log = load_run_log(run_log)
    direct = mujoco.MjModel.from_xml_string(str(log["model_xml"]))
    assert mjb(log["model"]) == mjb(direct)


def test_a_huge_builtin_texture_fails_fast_in_little_memory(run_log, tmp_path):
    """60000 x 60000 would be 10.8 GB: refused in under a second, in a process whose address
    space is capped at 1 GiB (the compile would need ten times that)."""
    path = _log_with(run_log, tmp_path / "log.npz",
                     model_xml=np.array(HOSTILE_MODELS["huge-texture"][0]))
    code = ("import resource, sys, time; "
            "resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30)); "
            "from hdfrms_mj.errors import HdfrmsError; "
            "from hdfrms_mj.outputs.run_log import load_run_log\n"
            "t = time.perf_counter()\ntry:\n    load_run_log(sys.argv[1])\n"
            "except HdfrmsError as e:\n    print(time.perf_counter() - t, e)")
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    seconds, message = done.stdout.split(" ", 1)
    assert float(seconds) < 1.0 and "is over a limit" in message


# -- the archive ---------------------------------------------------

def _archive(path: Path, members: dict[str, bytes], declare: dict[str, int] | None = None):
    """A zip of ``members``; ``declare`` overrides a member's declared uncompressed size."""
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for info in archive.infolist():
            info.file_size = (declare or {}).get(info.filename, info.file_size)
    return path


def _npy(array: np.ndarray) -> bytes:
    from io import BytesIO

    buffer = BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _lying_header(shape: tuple) -> bytes:
    """A 1.0 .npy of float64 that declares ``shape`` but holds 8 bytes of data."""
    header = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + \
        b"\0" * 8


def _huge_directory(path: Path, members: dict[str, bytes]) -> None:
    """A log whose zip end record declares a 4 GiB central directory."""
    _archive(path, members)
    data = bytearray(path.read_bytes())
    at = data.rfind(b"PK\x05\x06")
    data[at + 12:at + 16] = (2**32 - 1).to_bytes(4, "little")
    path.write_bytes(bytes(data))


HOSTILE_ARCHIVES = {
    "huge-declared-member": (lambda p, log: _archive(p, log, {"qpos.npy": 2**42}),
                             "declares 4398046511104 bytes"),
    "huge-declared-total": (lambda p, log: _archive(p, log, dict.fromkeys(
        ["t.npy", "qpos.npy", "payload.npy"], 2**30)), "bytes together"),
    "lying-npy-shape": (lambda p, log: _archive(p, {**log, "qpos.npy": _lying_header(
        (10**6, 10**6))}), "declares shape (1000000, 1000000)"),
    "many-members": (lambda p, log: _archive(p, {f"m{i}.npy": log["t.npy"] for i in range(100)}),
                     "declares 100 members"),
    "pickled-member": (lambda p, log: _archive(p, {**log, "t.npy": _npy(
        np.array([{"a": 1}], dtype=object))}), "dtype |O"),
    "huge-directory": (_huge_directory, "in 4294967295 bytes"),
    "plain-npy": (lambda p, _: p.write_bytes(_npy(np.zeros((10, 3)))), "a plain .npy array"),
}


@pytest.fixture(scope="module")
def log_members(run_log) -> dict[str, bytes]:
    with zipfile.ZipFile(run_log) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


@pytest.mark.parametrize("kind", HOSTILE_ARCHIVES)
def test_an_archive_that_declares_too_much_is_refused_before_reading(tmp_path, log_members,
                                                                      kind):
    make, expected = HOSTILE_ARCHIVES[kind]
    path = tmp_path / "log.npz"
    make(path, log_members)
    assert expected in _refusal(path)


# -- the commands that read logs -------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("command", ["view", "render"])
@pytest.mark.parametrize("kind", ["include", "texture-file", "huge-texture", "entity-bomb",
                                  "huge-declared-member", "plain-npy"])
def test_view_and_render_of_a_hostile_log_end_in_one_line(run_log, log_members, tmp_path,
                                                          command, kind):
    path = tmp_path / "log.npz"
    if kind in HOSTILE_MODELS:
        _log_with(run_log, path, model_xml=np.array(HOSTILE_MODELS[kind][0]))
    else:
        HOSTILE_ARCHIVES[kind][0](path, log_members)
    out = tmp_path / "video.mp4"
    args = ["--no-browser"] if command == "view" else ["--out", str(out)]
    done = subprocess.run([*HDFRMS, command, str(path), *args], capture_output=True,
                          text=True, timeout=120,
                          env=dict(os.environ, HOME=str(tmp_path)))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("hdfrms: error: ") and "Traceback" not in done.stderr
    assert "http://" not in done.stdout and not out.exists()
