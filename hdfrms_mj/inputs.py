"""The one validation layer for what a user hands in, shared by the CLI and the Python API.

Numbers: real numbers (bools are not), finite, within stated ranges with upper bounds.
Files: regular files only (no ``/dev/zero``, no named pipe), at most :data:`MAX_FILE_BYTES`
checked before reading, UTF-8 text, TOML nested at most :data:`MAX_TOML_DEPTH` deep. Names:
no terminal control characters. Every violation raises :class:`HdfrmsError` with one line.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path

from hdfrms_mj.errors import HdfrmsError

MAX_SEGMENTS = 200  # link-3 hinges: compiles in well under a second
MAX_DURATION_S = 3600.0  # simulated seconds of one run
MAX_PAYLOAD_KG = 2000.0  # over three times the paper's 600 kg
MAX_STEPS = 10_000_000  # bench steps per measurement
MAX_SEED = 2**64 - 1  # numpy's generators take any 64-bit seed (a sweep's SeedSequence)
MAX_EXAGGERATION = 1000.0
MAX_FILE_BYTES = 1 << 20  # a scenario, preset or rig TOML file
MAX_TOML_DEPTH = 8  # tables and arrays inside each other


def number(value, what: str, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, integer: bool = False, unit: str = ""):
    """``value`` as a float (or int with ``integer``): a real number, finite, in the range
    ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); ``what`` names it in the error."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HdfrmsError(f"{what} = {safe_repr(value)} must be a number")
    if isinstance(value, int) and abs(value) > 2**64:
        raise HdfrmsError(f"{what} = {safe_repr(value)} is out of range")
    if not math.isfinite(value):
        raise HdfrmsError(f"{what} = {value!r} must be a finite number")
    if integer and value != int(value):
        raise HdfrmsError(f"{what} = {value!r} must be an integer")
    below = lo is not None and (value <= lo if lo_open else value < lo)
    if below or (hi is not None and value > hi):
        low = "" if lo is None else f"{'above' if lo_open else 'at least'} {lo:g}"
        high = "" if hi is None else f"at most {hi:g}"
        raise HdfrmsError(f"{what} = {value!r}{unit} must be "
                          + " and ".join(x for x in (low, high) if x) + unit)
    return int(value) if integer else float(value)


def finite_number(value, what: str) -> float:
    """A finite real number of a file (not a bool; an integer within 2^63), as a float; else
    one line naming ``what`` (``"preset x.toml: [fluid] supply_pa"``) and the value."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HdfrmsError(f"{what} = {safe_repr(value)} must be a number")
    if isinstance(value, int) and abs(value) > 2**63:
        raise HdfrmsError(f"{what} = {safe_repr(value)} is out of range")
    value = float(value)
    if not math.isfinite(value):
        raise HdfrmsError(f"{what} = {value!r} must be a finite number")
    return value


def segments(value, what: str = "segments") -> int:
    """Hinges N of link 3: an integer, 1 <= N <= :data:`MAX_SEGMENTS`."""
    return number(value, what, lo=1, hi=MAX_SEGMENTS, integer=True)


def payload_kg(value, what: str = "payload") -> float:
    """A payload mass in kg, 0 <= m <= :data:`MAX_PAYLOAD_KG`."""
    return number(value, what, lo=0, hi=MAX_PAYLOAD_KG, unit="kg")


def duration_s(value, what: str = "duration_s") -> float:
    """Simulated time in s, 0 < T <= :data:`MAX_DURATION_S`."""
    return number(value, what, lo=0, lo_open=True, hi=MAX_DURATION_S, unit="s")


def seed(value, what: str = "seed") -> int:
    """A random seed: an integer, 0 <= seed <= 2**64 - 1."""
    return number(value, what, lo=0, hi=MAX_SEED, integer=True)


def steps(value, what: str = "steps") -> int:
    """Steps per measurement: an integer, 1 <= n <= :data:`MAX_STEPS`."""
    return number(value, what, lo=1, hi=MAX_STEPS, integer=True)


def exaggeration(value, what: str = "exaggeration") -> float:
    """Factor on the link-3 hinge angles in a video, 0 < x <= :data:`MAX_EXAGGERATION`."""
    return number(value, what, lo=0, lo_open=True, hi=MAX_EXAGGERATION)


def _unsafe(ch: str) -> bool:
    code = ord(ch)
    return code < 0x20 or 0x7F <= code < 0xA0 or ch in "\u2028\u2029\u200e\u200f\u202a" \
        "\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069"


def safe_repr(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error lines (no huge ints)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**20:
        return f"an integer of {len(str(abs(value)))} digits" if abs(value) < 10**4000 \
            else "a huge integer"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def printable(text: str, limit: int = 80) -> str:
    """``text`` with control and bidi characters escaped (``\\x1b``) and cut to ``limit``:
    safe to print on a terminal."""
    out = "".join(ch.encode("unicode_escape").decode("ascii") if _unsafe(ch) else ch
                  for ch in str(text))
    return out if len(out) <= limit else out[:limit - 3] + "..."


def name(value, what: str = "name", limit: int = 200) -> str:
    """A name that will be printed: a string without control characters, at most ``limit``."""
    if not isinstance(value, str):
        raise HdfrmsError(f"{what} must be a string, not {type(value).__name__}")
    if any(_unsafe(ch) for ch in value):
        raise HdfrmsError(f"{what} {printable(value)} holds control characters")
    if len(value) > limit:
        raise HdfrmsError(f"{what} of {len(value)} characters is too long (at most {limit})")
    return value


def read_text(path: str | os.PathLike, what: str, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``max_bytes``, checked before
    reading (a device, named pipe or folder is refused without opening it)."""
    path = Path(path)
    shown = printable(str(path))
    try:
        st = os.stat(path)
    except OSError as exc:
        raise HdfrmsError(f"{what} {shown} cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise HdfrmsError(f"{what} {shown} is not a regular file")
    if st.st_size > max_bytes:
        raise HdfrmsError(f"{what} {shown} has {st.st_size} bytes (at most {max_bytes})")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise HdfrmsError(f"{what} {shown} cannot be read ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise HdfrmsError(f"{what} {shown} is larger than {max_bytes} bytes")
    if b"\x00" in data:
        raise HdfrmsError(f"{what} {shown} is not a text file (it holds NUL bytes: binary or "
                          "UTF-16)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HdfrmsError(f"{what} {shown} is not UTF-8 text (byte {exc.start}); save it as "
                          "UTF-8") from None


def _depth(text: str) -> int:
    """An upper bound on the nesting of TOML arrays and inline tables (brackets outside
    strings are counted; strings only lower the count)."""
    deepest = level = 0
    for ch in text:
        if ch in "[{":
            level += 1
            deepest = max(deepest, level)
        elif ch in "]}":
            level = max(0, level - 1)
        elif ch == "\n":
            level = 0 if level <= 2 else level  # a table header [a] or [[a]] closes by line
    return deepest


def parse_toml(text: str, source: str) -> dict:
    """``tomllib.loads(text)`` with nesting at most :data:`MAX_TOML_DEPTH`; errors in one
    line that names ``source``."""
    if _depth(text) > MAX_TOML_DEPTH + 2:
        raise HdfrmsError(f"{source}: nested deeper than {MAX_TOML_DEPTH} levels")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HdfrmsError(f"{source}: not valid TOML ({printable(str(exc), 120)})") from None
    except (RecursionError, MemoryError, ValueError):
        raise HdfrmsError(f"{source}: not valid TOML (nested too deep or a number too "
                          "large)") from None


def did_you_mean(word, known) -> str:
    """``"; did you mean 'x'?"`` with the entry of ``known`` closest to ``word`` (difflib's
    ratio at least 0.6), or ``""`` when none is close: appended to an "unknown name" line."""
    import difflib

    close = difflib.get_close_matches(str(word), [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean '{printable(close[0])}'?" if close else ""


def choice_hint(message: str) -> str:
    """argparse's ``invalid choice: 'x' (choose from 'a', 'b')`` with :func:`did_you_mean`
    added; any other message unchanged."""
    import re

    found = re.search(r"invalid choice: '(.*)' \(choose from (.*)\)$", message)
    if not found:
        return message
    known = re.findall(r"'([^']*)'", found.group(2))
    return message + did_you_mean(found.group(1), known)
