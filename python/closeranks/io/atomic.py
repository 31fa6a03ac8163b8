"""The one atomic writer: every file closeranks writes goes through here.

A file is first written under a temporary name inside a new private folder (made by
:func:`tempfile.mkdtemp`: a fresh name, mode 0700, so nobody else can plant a link at
the name the writer opens) in the target's own folder, flushed to disk, given the
permissions ``open()`` would give, then renamed over the target. A failure at any point
(an error, a full disk, Ctrl-C) removes the temporary folder, so the target is either
the old file or the whole new one, never half of it. A target that is a device, a pipe
or a socket (``-o /dev/null``) is written into directly: it holds no file to keep.
Errors name the path asked for, never the temporary one.

Several files that belong together (the outputs of ``closeranks simulate``) are written
through :func:`staged`: all of them are written first, then all renamed into place, so
when one fails none appears and the earlier ones stay.

>>> import os, tempfile
>>> path = os.path.join(tempfile.mkdtemp(), "note.txt")
>>> write_text(path, "hello\\n")
>>> open(path).read()
'hello\\n'
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..errors import FormationError, FormationFileError

__all__ = ["replacing", "open_atomic", "staged", "Staging", "write_bytes", "write_text", "write_json", "write_npz"]

PathLike = str | os.PathLike[str]


def _folder(target: Path) -> Path:
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise FormationFileError(f"{target}: folder {folder} does not exist")
    return folder


def _is_special(target: Path) -> bool:
    """Is ``target`` (or what a link there points to) an existing file that is neither
    a regular file nor a folder: a device (``/dev/null``), a pipe, a socket? Such a
    target is written into, never replaced: a rename over it would put a regular file
    in the place of the device."""
    try:
        mode = target.stat().st_mode
    except (OSError, ValueError):
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _file_mode(target: Path) -> int:
    """The mode of the file being replaced, or what ``open()`` would give a new one."""
    try:
        return target.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _sync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _private_folder(target: Path, folder: Path) -> str:
    """A new folder (0700) next to ``target`` for its temporary file."""
    try:
        return tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(target)) from None


def _ours(path: object, folder: str) -> bool:
    """Whether an OSError's file name is one of our temporary ones (or missing, as for
    a full disk while writing)."""
    if path is None:
        return True
    try:
        name = os.path.abspath(os.fsdecode(path))  # type: ignore[arg-type]
    except TypeError:
        return False
    return name == folder or name.startswith(folder + os.sep)


def _naming(exc: OSError, target: Path) -> OSError:
    """``exc`` naming ``target`` instead of a temporary file."""
    new = OSError(exc.errno, exc.strerror or str(exc), str(target))
    new.__cause__ = None
    new.__suppress_context__ = True
    return new


@contextmanager
def replacing(path: PathLike) -> Iterator[str]:
    """Context manager: a temporary path to write instead of ``path``.

    The temporary file exists (empty) and has the target's own name (in a private
    folder), so writers that choose a format by suffix (Pillow, ffmpeg) work. When the
    block ends normally the file is synced and renamed over ``path``; when it raises,
    the temporary folder is removed.

    Raises
    ------
    FormationFileError
        If the folder of ``path`` does not exist.
    OSError
        From the file system, naming ``path`` (not the temporary name).
    """
    target = Path(path)
    if _is_special(target):
        yield str(target)
        return
    folder = _folder(target)
    private = _private_folder(target, folder)
    tmp = os.path.join(private, target.name)
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        yield tmp
        os.chmod(tmp, _file_mode(target))  # made 0600; give what open() would
        _sync(tmp)
        os.replace(tmp, target)
    except OSError as exc:
        shutil.rmtree(private, ignore_errors=True)
        if _ours(exc.filename, os.path.abspath(private)):
            raise _naming(exc, target) from None
        raise
    except BaseException:
        shutil.rmtree(private, ignore_errors=True)
        raise
    else:
        shutil.rmtree(private, ignore_errors=True)


@contextmanager
def open_atomic(
    path: PathLike, mode: str = "w", *, encoding: str | None = "utf-8", newline: str | None = None
) -> Iterator[IO[Any]]:
    """Context manager: a file object whose content replaces ``path`` atomically.

    ``mode`` is ``"w"`` (text, ``encoding``) or ``"wb"``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"open_atomic mode must be 'w' or 'wb', got {mode!r}")
    with replacing(path) as tmp:
        if mode == "wb":
            with open(tmp, "wb") as fh:
                yield fh
        else:
            with open(tmp, "w", encoding=encoding, newline=newline) as fh:
                yield fh


class Staging:
    """Temporary paths for files written together (see :func:`staged`)."""

    def __init__(self) -> None:
        self._folders: dict[str, str] = {}  # target folder -> private staging folder
        self._files: list[tuple[str, Path]] = []  # (temporary path, target)

    def path(self, target: PathLike) -> str:
        """A temporary path to write instead of ``target`` (any writer may write it,
        e.g. through :func:`replacing`); it is renamed over ``target`` when the whole
        batch succeeded."""
        target = Path(target)
        if _is_special(target):
            return str(target)
        folder = _folder(target)
        key = os.path.abspath(folder)
        if key not in self._folders:
            self._folders[key] = _private_folder(target, folder)
        tmp = os.path.join(self._folders[key], target.name)
        if any(t == tmp for t, _ in self._files):
            raise FormationError(f"internal error: {target} is written twice in one batch")
        self._files.append((tmp, target))
        return tmp

    def _commit(self) -> None:
        for tmp, target in self._files:
            if not os.path.exists(tmp):
                raise FormationError(f"internal error: {target} was not written")
            os.chmod(tmp, _file_mode(target))
            _sync(tmp)
        for tmp, target in self._files:
            os.replace(tmp, target)

    def _discard(self) -> None:
        for private in self._folders.values():
            shutil.rmtree(private, ignore_errors=True)

    def _naming(self, exc: OSError) -> OSError | None:
        for tmp, target in self._files:
            if exc.filename is not None and _ours(exc.filename, os.path.abspath(tmp)):
                return _naming(exc, target)
        if exc.filename is None and self._files:
            return _naming(exc, self._files[-1][1])  # the file being written when it failed
        return None


@contextmanager
def staged() -> Iterator[Staging]:
    """Context manager for files that appear together or not at all.

    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with staged() as batch:
    ...     write_text(batch.path(os.path.join(d, "a.txt")), "a")
    ...     write_text(batch.path(os.path.join(d, "b.txt")), "b")
    >>> sorted(os.listdir(d))
    ['a.txt', 'b.txt']
    """
    batch = Staging()
    try:
        yield batch
        batch._commit()
    except OSError as exc:
        batch._discard()
        renamed = batch._naming(exc)
        if renamed is not None:
            raise renamed from None
        raise
    except BaseException:
        batch._discard()
        raise
    else:
        batch._discard()


def write_bytes(path: PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with open_atomic(path, "wb") as fh:
        fh.write(data)


def write_text(path: PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with open_atomic(path, "w") as fh:
        fh.write(text)


def write_json(path: PathLike, doc: Any, *, indent: int | None = 1) -> None:
    """Write ``doc`` as strict JSON (no NaN or infinity) plus a newline to ``path``
    atomically.

    The text is encoded before the file is created, so a document that is not JSON
    leaves nothing behind.

    Raises
    ------
    FormationFileError
        If ``doc`` is not JSON data (a NaN, an object JSON cannot hold, a cycle).
    """
    try:
        text = json.dumps(doc, indent=indent, allow_nan=False)
    except (TypeError, ValueError, RecursionError) as exc:
        raise FormationFileError(f"{os.fspath(path)}: cannot be written as JSON: {exc}") from None
    write_text(path, text + "\n")


def write_npz(path: PathLike, **arrays: Any) -> None:
    """Write a compressed NumPy archive atomically (``.npz`` is appended when missing,
    as :func:`numpy.savez_compressed` does)."""
    p = os.fspath(path)
    if not p.endswith(".npz"):
        p += ".npz"
    with open_atomic(p, "wb") as fh:
        np.savez_compressed(fh, **arrays)
