"""A reference table of samples from a CSV file, read as untrusted input.

The file: UTF-8 text, a regular file of at most :data:`MAX_CSV_BYTES`
(:func:`hdfrms_mj.inputs.read_text`), at most :data:`MAX_ROWS` data rows, an optional
header line (its first field not a number), then rows ``t_s, theta1_rad, theta2_rad,
theta3_rad``: exactly four finite numbers, times strictly increasing from t >= 0, the last at
most :data:`hdfrms_mj.inputs.MAX_DURATION_S`. Blank lines and lines starting with ``#`` are
skipped. Every violation is one line naming the file and the row; nothing is written.
"""

from __future__ import annotations

import math

import numpy as np

from hdfrms_mj import inputs
from hdfrms_mj.errors import HdfrmsError

MAX_CSV_BYTES = 8 << 20  # 8 MiB: some 150 000 rows of full-precision numbers
MAX_ROWS = 100_000
COLUMNS = ("t_s", "theta1_rad", "theta2_rad", "theta3_rad")


def _row(fields, line_no, shown):
    if len(fields) != len(COLUMNS):
        raise HdfrmsError(f"{shown} row {line_no}: {len(fields)} columns, needs "
                          f"{len(COLUMNS)} ({', '.join(COLUMNS)})")
    values = []
    for name, text in zip(COLUMNS, fields, strict=True):
        try:
            value = float(text)
        except ValueError:
            raise HdfrmsError(f"{shown} row {line_no}: {name} "
                              f"'{inputs.printable(text.strip(), 40)}' is not a number") from None
        if not math.isfinite(value):
            raise HdfrmsError(f"{shown} row {line_no}: {name} = {text.strip()} must be finite")
        values.append(value)
    return values


def _is_header(fields) -> bool:
    try:
        float(fields[0])
    except ValueError:
        return True
    return False


def read_samples(path, what: str = "reference CSV") -> tuple[np.ndarray, np.ndarray]:
    """(times (n,) s, angles (n, 3) rad) of the CSV file ``path`` (see the module
    docstring); n >= 2."""
    text = inputs.read_text(path, what, MAX_CSV_BYTES)
    shown = f"{what} {inputs.printable(str(path), 300)}"
    lines = text.splitlines()
    rows, first = [], True
    for n, line in enumerate(lines, 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = stripped.split(",")
        if first and _is_header(fields):
            first = False
            continue
        first = False
        rows.append(_row(fields, n, shown))
        if len(rows) > MAX_ROWS:
            raise HdfrmsError(f"{shown} has more than {MAX_ROWS} rows")
    if len(rows) < 2:
        raise HdfrmsError(f"{shown} needs at least 2 rows of samples, has {len(rows)}")
    data = np.array(rows, float)
    t = data[:, 0]
    if t[0] < 0:
        raise HdfrmsError(f"{shown}: the first time {t[0]:g} s must be >= 0")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise HdfrmsError(f"{shown}: times must increase strictly (sample {i + 1} at "
                          f"{t[i]:g} s after {t[i - 1]:g} s)")
    if t[-1] > inputs.MAX_DURATION_S:
        raise HdfrmsError(f"{shown}: the last time {t[-1]:g} s is beyond "
                          f"{inputs.MAX_DURATION_S:g} s")
    return t, data[:, 1:]
