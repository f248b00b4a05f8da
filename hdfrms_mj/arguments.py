"""Argument types of the ``hdfrms`` command line (argparse ``type=`` functions).

Each converts one string and checks it with :mod:`hdfrms_mj.inputs` (the checks the Python
API applies too), or raises ``argparse.ArgumentTypeError`` with a message naming the value
(control characters escaped); the parser prints it as one line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hdfrms_mj import inputs
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.outputs.files import check_output_dir, check_output_file


def _typed(kind, check=None, need: str = "finite"):
    """An argparse ``type=``: ``kind`` (int or float) of the text, then ``check(value, what)``
    of :mod:`hdfrms_mj.inputs` (finite and in range); a failure says the value is not
    ``need``."""
    def parse(text: str):
        shown = inputs.printable(text, 40)
        try:
            value = kind(text)
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(
                f"'{shown}' is not {'an integer' if kind is int else 'a number'}") from None
        try:
            return inputs.number(value, shown) if check is None else check(value, shown)
        except HdfrmsError:
            raise argparse.ArgumentTypeError(f"'{shown}' is not {need}") from None

    parse.__name__ = need
    return parse


def _range(lo=None, hi=None, lo_open=False, integer=False):
    return lambda v, what: inputs.number(v, what, lo=lo, hi=hi, lo_open=lo_open,
                                         integer=integer)


finite = _typed(float)
nonnegative = _typed(float, _range(0), "a finite number >= 0")
positive = _typed(float, _range(0, lo_open=True), "positive")
payload_kg = _typed(float, inputs.payload_kg,
                    f"a finite mass from 0 to {inputs.MAX_PAYLOAD_KG:g} kg")
segments = _typed(int, inputs.segments, f"an integer from 1 to {inputs.MAX_SEGMENTS}")
duration = _typed(float, inputs.duration_s,
                  f"a duration above 0 and at most {inputs.MAX_DURATION_S:g} s")
seed = _typed(int, inputs.seed, "an integer from 0 to 2**64 - 1")
steps = _typed(int, inputs.steps, f"an integer of at least 1 (at most {inputs.MAX_STEPS})")
exaggeration = _typed(float, inputs.exaggeration,
                      f"a factor above 0 and at most {inputs.MAX_EXAGGERATION:g}")
port = _typed(int, _range(0, 65535, integer=True), "a port number (0 to 65535)")
workers = _typed(int, _range(1, integer=True), "a whole number of at least 1")


def _output(suffix: str | None):
    def parse(text: str) -> Path:
        try:
            return check_output_file(text, suffix)
        except HdfrmsError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = f"a {suffix} file" if suffix else "a file"
    return parse


output_file = _output(None)
json_file, xml_file, mp4_file = _output(".json"), _output(".xml"), _output(".mp4")


def output_dir(text: str) -> Path:
    """An output folder: existing or creatable, nothing but a folder (created at the end)."""
    try:
        return check_output_dir(text)
    except HdfrmsError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def choice(values):
    """An argparse ``type=`` for a name among ``values`` (escaped in the error)."""
    def parse(text: str) -> str:
        if text not in values:
            raise argparse.ArgumentTypeError(f"'{inputs.printable(text, 40)}' is not one of "
                                             + ", ".join(values))
        return text

    parse.__name__ = "a choice"
    return parse
