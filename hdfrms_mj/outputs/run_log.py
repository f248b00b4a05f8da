"""Writing a run log (``log.npz`` of ``hdfrms run``) and reading it back, checked.

Both go through the schema (:mod:`hdfrms_mj.runs.run_log_schema`): the file holds the
schema's series, the run's model and the scenario's name; a file read back is checked against
it (real float or bool dtypes, shapes, finite values, a strictly increasing time axis). Every
way a file can be wrong (missing, not a zip, truncated, someone else's ``.npz``, rows of
different lengths, a model that does not compile, states of another model) ends in one
:class:`~hdfrms_mj.errors.HdfrmsError` line that names the file and the problem, before
anything is rendered or served.
"""

from __future__ import annotations

import os
import zipfile
import zlib
from collections.abc import Mapping

import numpy as np

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.outputs.files import atomic_write
from hdfrms_mj.outputs.safe_model import compile_untrusted
from hdfrms_mj.outputs.safe_npz import check_npz
from hdfrms_mj.runs import run_log_schema as schema


def save_run_log(path, log: Mapping, scenario: str, spec: Mapping | None = None):
    """Write ``log``'s schema arrays, its model and ``scenario`` to ``path`` (compressed
    ``.npz``, whole or not at all), with ``spec`` (the run specification as ``metrics.json``
    records it: the designer's side and the plant's) as JSON text ``spec_json``; returns
    the path."""
    import json

    arrays = schema.saved_arrays(log, scenario)
    if spec is not None:
        arrays["spec_json"] = np.array(json.dumps(spec, sort_keys=True))
    return atomic_write(path, lambda p: np.savez_compressed(p, **arrays))


def _read(path: str, extra: tuple[str, ...]) -> dict:
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            missing = [k for k in schema.REPLAY_KEYS + tuple(extra) if k not in names]
            if missing:
                raise HdfrmsError(f"{path}: not an hdfrms run log (it has no "
                                  f"{', '.join(missing)})")
            return {k: npz[k] for k in npz.files}
    except HdfrmsError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise HdfrmsError(f"{path}: not a readable run log, truncated or not an .npz "
                          f"({reason})") from None


def load_run_log(path, extra: tuple[str, ...] = ()) -> dict:
    """The arrays of the run log at ``path``, checked against the schema; ``log["model"]``
    is its compiled MjModel. ``extra`` names keys needed beyond the replay keys (t, qpos,
    payload, model_xml). Raises HdfrmsError (one line) for anything that is not a whole run
    log."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise HdfrmsError(f"{path}: no such run log (write one with: hdfrms run SCENARIO "
                          "--out DIR)")
    check_npz(path)  # every declared size bounded before np.load reads a member
    log = _read(path, extra)
    schema.check(log, path)
    model = compile_untrusted(str(log["model_xml"]), f"{path}: the model saved in the log")
    if log["qpos"].shape[1] != model.nq:
        raise HdfrmsError(f"{path}: qpos has {log['qpos'].shape[1]} columns but the saved "
                          f"model has nq = {model.nq}")
    log["model"] = model
    return log
