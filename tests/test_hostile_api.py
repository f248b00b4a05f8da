"""The Python API refuses what the command line refuses (issue 16): bools are not numbers,
ranges have upper bounds, names hold no control characters; a failed save leaves nothing;
a render's memory does not grow with the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdfrms_mj import inputs
from hdfrms_mj.errors import HdfrmsError

pytestmark = pytest.mark.xdist_group("hostile_api")  # module fixtures once


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A real short run's log."""
    from hdfrms_mj import api
    from hdfrms_mj.outputs.run_log import save_run_log

    d = tmp_path_factory.mktemp("api")
    save_run_log(d / "log.npz", api.run("nominal-0kg", duration_s=0.05).log, "nominal-0kg")
    return d


# -- the Python API refuses what the CLI refuses ------------------------------------------

def _paper():
    from hdfrms_mj.params import load_preset

    return load_preset("paper")


API_CASES = [
    ("check_payload True", lambda: inputs.payload_kg(True)),
    ("check_payload 1e300", lambda: __import__("hdfrms_mj.params").params.check_payload(1e300)),
    ("check_payload bool", lambda: __import__("hdfrms_mj.params").params.check_payload(True)),
    ("check_segments 201", lambda: __import__("hdfrms_mj.params").params.check_segments(201)),
    ("check_segments True", lambda: __import__("hdfrms_mj.params").params.check_segments(True)),
    ("check_segments 1e400", lambda: __import__("hdfrms_mj.params").params.check_segments(
        10**400)),
    ("replace nan", lambda: _paper().replace(fluid__supply_pa=math.nan)),
    ("replace bool", lambda: _paper().replace(fluid__supply_pa=True)),
    ("replace string", lambda: _paper().replace(fluid__supply_pa="2e7")),
    ("replace negative", lambda: _paper().replace(fluid__bulk_modulus_pa=-1.0)),
    ("replace table", lambda: _paper().replace(fluid=3)),
    ("replace name", lambda: _paper().replace(name="\x1b[31m")),
]


def _scenario():
    from hdfrms_mj.runs.scenarios import load_scenario

    return load_scenario("nominal-0kg")


API_CASES += [(f"with_overrides {k}={v!r}", (lambda k=k, v=v: _scenario().with_overrides(
    **{k: v}))) for k, v in (("seed", -1), ("seed", True), ("seed", 2**70), ("segments", True),
                             ("segments", 3000), ("duration_s", 1e308), ("duration_s", True),
                             ("payload_kg", True), ("payload_kg", 1e300),
                             ("payload_kg", math.nan), ("controller", "\x1b[2J"))]


@pytest.mark.parametrize("call", [c for _, c in API_CASES], ids=[n for n, _ in API_CASES])
def test_the_python_api_refuses_what_the_cli_refuses(call):
    with pytest.raises(HdfrmsError) as info:
        call()
    assert "\n" not in str(info.value) and "\x1b" not in str(info.value)


def test_api_render_refuses_nan_exaggeration_before_writing(files, tmp_path):
    from hdfrms_mj import api

    with pytest.raises(HdfrmsError):
        api.render(files / "log.npz", tmp_path / "v.mp4", exaggeration=math.nan)
    assert list(tmp_path.iterdir()) == []


# -- all or nothing, and a render whose memory does not grow with the run -----------------

def test_a_failure_while_saving_removes_what_the_run_wrote(tmp_path, monkeypatch):
    from hdfrms_mj import api
    from hdfrms_mj.outputs import plots

    result = api.run("nominal-0kg", duration_s=0.05)

    def broken(*args, **kwargs):
        del args, kwargs
        raise HdfrmsError("disk full (simulated)")

    monkeypatch.setattr(plots, "write_run_plots", broken)
    with pytest.raises(HdfrmsError, match="disk full"):
        result.save(tmp_path / "new")  # log.npz is written before the plots
    assert not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "notes.txt").write_text("mine")
    with pytest.raises(HdfrmsError, match="disk full"):  # replacing: the old files stay
        result.save(tmp_path / "old", overwrite=True)
    assert [p.name for p in (tmp_path / "old").iterdir()] == ["notes.txt"]


@pytest.mark.slow
def test_render_of_a_1000_s_log_streams_its_frames(files, tmp_path):
    """A 1000 s log (t every 1 ms, qpos of a real run tiled): rendering keeps one frame at a
    time. Rendered at 0.02 and 0.1 frames per simulated second (21 and 101 frames), the peak
    of traced memory differs by far less than the 80 extra frames (80 x 0.69 MB = 55 MB)
    would take if they were buffered, and stays under 1 GB with the 100 MB log."""
    import tracemalloc

    from hdfrms_mj import api
    from hdfrms_mj.outputs.video import iter_frames, read_video, write_video

    short = api.load_log(files / "log.npz")
    n = 1_000_001
    reps = -(-n // len(short["qpos"]))
    log = {"t": np.arange(n) * 1e-3, "qpos": np.tile(short["qpos"], (reps, 1))[:n],
           "payload": np.zeros(n), "model_xml": short["model_xml"]}
    log_bytes = log["t"].nbytes + log["qpos"].nbytes + log["payload"].nbytes
    peaks = {}
    for fps in (0.02, 0.1):
        tracemalloc.start()
        count = write_video((f for _, f in iter_frames(log, fps=fps)), tmp_path / f"{fps}.mp4",
                            fps=1)
        peaks[fps] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert count == round(1000 * fps) + 1
    assert len(read_video(tmp_path / "0.1.mp4")) == 101
    assert peaks[0.1] - peaks[0.02] < 20e6, peaks
    assert log_bytes + peaks[0.1] < 1e9, (log_bytes, peaks)
