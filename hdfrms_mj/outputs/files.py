"""Output files written whole or not at all: a temporary file beside the target, then rename.

A target is written only where it is a regular file or does not exist yet: a directory, a
symbolic link or a special file (``/dev/null``, a FIFO, ``/dev/stdout``) is refused before
any work (:func:`check_output_file`). Inside :func:`all_or_nothing`, a failure removes every
file the block created, so that a command leaves all its outputs or none.

An output folder is written only when it is new or empty, or with ``overwrite`` (the CLI's
``--overwrite``, :func:`overwriting`): then every entry an earlier run left there is removed
just before the new files, written to temporary files beside their targets, are renamed in
(:func:`output_folder`), so the folder holds exactly the new run's files, and a run that
fails leaves the earlier files as they were.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from hdfrms_mj.errors import HdfrmsError

MAX_NAME_BYTES = 255  # one path component (NAME_MAX on Linux)
MAX_PATH_BYTES = 4096  # PATH_MAX
_created: list[list[Path]] = []  # one list per open all_or_nothing block
_staged: list[tuple[Path, list[tuple[Path, Path]]]] = []  # per overwriting output_folder:
# (its folder, [(temporary file, target)]), renamed in when the block ends
_cli_overwrite = [False]  # the command line's --overwrite, for the command that runs


def _check_length(path: Path) -> None:
    text = os.fsencode(str(path))
    if len(text) > MAX_PATH_BYTES or any(len(os.fsencode(part)) > MAX_NAME_BYTES
                                         for part in path.parts):
        raise HdfrmsError(f"output path of {len(text)} bytes is too long (a name may have "
                          f"{MAX_NAME_BYTES} bytes, a path {MAX_PATH_BYTES})")


def _shown(path: Path) -> str:
    """The path for a message, its end kept (the file's own name) when it is long."""
    text = str(path)
    return text if len(text) <= 80 else "..." + text[-77:]


def check_output_file(path: str | os.PathLike, suffix: str | None = None) -> Path:
    """``path`` as a file this program may write: a non-empty name (with ``suffix`` if
    given) in an existing writable folder, and not a directory, symlink or special file."""
    text = os.fspath(path)
    if not str(text).strip():
        raise HdfrmsError("an output file name must not be empty")
    path = Path(text)
    _check_length(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise HdfrmsError(f"cannot write {_shown(path)} ({exc.strerror})") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise HdfrmsError(f"cannot write {_shown(path)}: it is a symbolic link")
        if stat.S_ISDIR(st.st_mode):
            raise HdfrmsError(f"cannot write {_shown(path)}: it is a folder")
        if not stat.S_ISREG(st.st_mode):
            raise HdfrmsError(f"cannot write {_shown(path)}: it is a special file "
                              "(device, pipe or socket), not a regular file")
    if suffix is not None and path.suffix.lower() != suffix:
        raise HdfrmsError(f"output file {_shown(path)} must end in {suffix}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise HdfrmsError(f"cannot write {_shown(path)}: folder {_shown(folder)} does not "
                          "exist or is not writable")
    return path


@contextlib.contextmanager
def overwriting(flag: bool) -> Iterator[None]:
    """While the block runs, every output folder may be overwritten when ``flag`` is true
    (the CLI's ``--overwrite`` for the command it runs)."""
    before = _cli_overwrite[0]
    _cli_overwrite[0] = bool(flag)
    try:
        yield
    finally:
        _cli_overwrite[0] = before


def overwrite_requested(overwrite: bool | None = None) -> bool:
    """``overwrite`` if given, else whether the command line said ``--overwrite``."""
    return _cli_overwrite[0] if overwrite is None else bool(overwrite) or _cli_overwrite[0]


def folder_entries(folder: str | os.PathLike) -> list[str]:
    """The names in ``folder`` (hidden ones included), sorted; none if it is not a folder."""
    try:
        return sorted(os.listdir(folder))
    except OSError:
        return []


def own_folder(folder: str | os.PathLike, default: str, names: Iterable[str]) -> bool:
    """Whether ``folder`` is a command's ``default`` folder holding nothing but files of the
    ``names`` that command writes (so that a re-run replaces all of them, leaving none of an
    earlier run behind)."""
    entries = folder_entries(folder)
    path = Path(folder)
    return (bool(entries) and path.absolute() == Path(default).absolute()
            and set(entries) <= set(names)
            and all((path / n).is_file() and not (path / n).is_symlink() for n in entries))


def _not_empty(path: Path, entries: list[str]) -> HdfrmsError:
    shown = ", ".join(entries[:4]) + (f" and {len(entries) - 4} more" if len(entries) > 4
                                      else "")
    return HdfrmsError(f"output folder {_shown(path)} is not empty ({shown}): choose a new or "
                       "empty folder, or add --overwrite (overwrite=True in the Python API) "
                       "to replace what is there")


def _check_replaceable(path: Path) -> None:
    """A folder that --overwrite may empty: not the working folder or one above it, not
    the home folder, not a git checkout."""
    here, target = Path.cwd().resolve(), path.resolve()
    if target == here or target in here.parents or target == Path.home().resolve() \
            or (target / ".git").exists():
        raise HdfrmsError(f"--overwrite empties the output folder first: {_shown(path)} is "
                          "the working folder, one above it, the home folder or a git "
                          "checkout; choose a folder of its own")


def check_output_dir(folder: str | os.PathLike, names: Iterable[str] = (),
                     overwrite: bool | None = None, contents: bool = True) -> Path:
    """``folder`` as an output folder (existing or to be created) whose files ``names`` can
    each be written (:func:`check_output_file`); nothing is created. With ``contents``, an
    existing folder must be empty unless ``overwrite`` (default: the command line's
    ``--overwrite``)."""
    text = os.fspath(folder)
    if not str(text).strip():
        raise HdfrmsError("an output folder name must not be empty")
    path = Path(text)
    _check_length(path)
    if path.is_symlink() and not path.is_dir():
        raise HdfrmsError(f"output folder {_shown(path)} is a broken symbolic link")
    if path.exists() and not path.is_dir():
        raise HdfrmsError(f"output folder {_shown(path)} exists and is not a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK):
            raise HdfrmsError(f"output folder {_shown(path)} is not writable")
        entries = folder_entries(path) if contents else []
        if entries and not overwrite_requested(overwrite):
            raise _not_empty(path, entries)
        if entries:
            _check_replaceable(path)
        for name in names:
            check_output_file(path / name)
    else:
        parent = next((p for p in path.absolute().parents if p.exists()), None)
        if parent is None or not parent.is_dir() or not os.access(parent, os.W_OK):
            raise HdfrmsError(f"output folder {_shown(path)} cannot be created")
    return path


def ensure_writable_dir(folder: str | Path) -> Path:
    """Create ``folder`` if needed and check that files can be written in it (what it holds
    is :func:`output_folder`'s concern)."""
    path = check_output_dir(folder, contents=False)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HdfrmsError(f"output folder {_shown(path)} cannot be created "
                          f"({exc.strerror})") from None
    if not path.is_dir() or not os.access(path, os.W_OK):
        raise HdfrmsError(f"output folder {_shown(path)} is not a writable folder")
    return path


@contextlib.contextmanager
def all_or_nothing() -> Iterator[list[Path]]:
    """A block whose new output files are removed again if it raises (any exception,
    KeyboardInterrupt included); yields the list of the files it created."""
    created: list[Path] = []
    _created.append(created)
    try:
        yield created
    except BaseException:
        for path in reversed(created):
            with contextlib.suppress(OSError):
                path.unlink()
        raise
    finally:
        _created.remove(created)


def remove_entries(folder: Path, names: list[str]) -> None:
    """Remove the files and folders ``names`` of ``folder`` (what --overwrite replaces)."""
    for name in names:
        entry = folder / name
        try:
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink(missing_ok=True)
        except OSError as exc:
            raise HdfrmsError(f"--overwrite cannot remove {_shown(entry)} "
                              f"({exc.strerror or exc})") from None


@contextlib.contextmanager
def _replacing(path: Path, old: list[str]) -> Iterator[None]:
    """Stage the block's writes into ``path``; at its end remove ``old`` (the entries of an
    earlier run) and rename the new files in; on failure drop the staged files."""
    staged: list[tuple[Path, Path]] = []
    _staged.append((path.resolve(), staged))
    try:
        yield
    except BaseException:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        _staged.pop()
    try:
        remove_entries(path, [n for n in old if not any(t.name == n for t, _ in staged)])
        for tmp, target in staged:
            os.replace(tmp, target)
    except BaseException:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def output_folder(folder: str | os.PathLike, names: Iterable[str] = (),
                  overwrite: bool | None = None) -> Iterator[Path]:
    """Check ``folder`` and its files ``names``, create it if needed and yield it inside
    :func:`all_or_nothing`: on failure the files written and a folder made here go again.

    A folder that holds files is refused unless ``overwrite`` (default: the command line's
    ``--overwrite``); then the files written in the block wait as temporary files, and when
    it ends everything that was in the folder is removed and they are renamed in."""
    names = list(names)
    path = check_output_dir(folder, names, overwrite)
    made = not path.exists()
    path = ensure_writable_dir(path)
    old = folder_entries(path)
    try:
        with all_or_nothing(), (_replacing(path, old) if old else contextlib.nullcontext()):
            yield path
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                path.rmdir()
        raise


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary file in the target's folder, then rename it onto
    the target (which must be a regular file or not exist: :func:`check_output_file`)."""
    path = check_output_file(path)
    existed = path.exists()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem[:40]}.", suffix=path.suffix,
                               dir=path.parent if str(path.parent) else Path("."))
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp creates 0600; outputs are ordinary files
        if _staged and path.parent.resolve() == _staged[-1][0]:
            _staged[-1][1].append((tmp_path, path))  # renamed in when the folder's block ends
            return path
        os.replace(tmp_path, path)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        raise HdfrmsError(f"cannot write {_shown(path)} ({exc.strerror or exc})") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    if not existed and _created:
        _created[-1].append(path)
    return path


def write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_json(path: str | Path, obj) -> Path:
    return write_text(path, json.dumps(obj, indent=2) + "\n")
