"""Atomic file and directory writes.

Everything rovlab writes to disk (results, tables, figures, reports) goes through this module so
that a file under its final name is always complete: the content is first written to a temporary
sibling (same directory, hence same file system) and then moved into place with
:func:`os.replace`, which is atomic on POSIX and on Windows.  If the writer fails, or the process
is interrupted, the final name keeps its old content (or stays absent) and the temporary file is
removed.

Temporary names start with a dot and contain ``.tmp`` before the final suffix
(``.result-1a2b3c4d.tmp.nc`` for ``result.nc``), so writers that choose a format from the file
extension (matplotlib ``savefig``, for example) still see the right one.

Output folders (``--out DIR``) are built the same way, whole (`atomic_directory`), and carry a
manifest (`OUTPUT_MARKER`: the command kind and every file rovlab wrote, with size and SHA-256), so
that nothing rovlab did not write is ever deleted: a folder is replaced only if every entry in it
is rovlab's own unchanged output of the same kind of command; otherwise rovlab refuses, naming the
entries, or with ``overwrite`` keeps them (moved into the new folder).  `check_output_directory`
runs these checks (and the ones of the path: writable, not a mount point, not full) before any
work.  One run at a time writes a folder (`output_lock`: a second one is refused, naming the
first one's pid); ``docs/output.md`` describes the rules.
"""

from __future__ import annotations

import contextlib
import contextvars
import datetime
import errno
import hashlib
import json
import logging
import math
import os
import re
import shutil
import signal
import socket
import stat
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np

from rovlab.errors import InputError, RovlabError

__all__ = ["atomic_write", "atomic_write_text", "atomic_write_json", "atomic_write_many", "json_text",
           "atomic_directory",
           "check_output_directory", "output_policy", "OutputPolicy", "OUTPUT_MARKER", "survey_output",
           "OutputSurvey", "read_manifest", "write_manifest", "hash_files", "recover_siblings",
           "fault_error", "describe", "output_lock", "lock_path"]

_log = logging.getLogger("rovlab")

T = TypeVar("T")


def _temp_sibling(path: Path, kind: str = "tmp") -> Path:
    """Return an unused hidden sibling name of ``path`` that keeps its suffix."""
    token = uuid.uuid4().hex[:12]
    return path.with_name(f".{path.stem}-{token}.{kind}{path.suffix}")


def _is_temp_sibling(name: str, path: Path, kind: str = "tmp") -> bool:
    """``name`` is one `_temp_sibling` gives ``path`` (what a writer killed mid-write leaves)."""
    return re.fullmatch(rf"\.{re.escape(path.stem)}-[0-9a-f]{{12}}\.{kind}{re.escape(path.suffix)}", name) is not None


def _fsync(path: Path) -> None:
    """Flush a file's data (or a directory's entries) to the disk, where the OS allows it.

    For a file this runs before the rename, otherwise a power cut right after the rename can
    leave a complete-looking but empty file on some file systems; for a directory it makes the
    rename itself durable (not supported on Windows, where it is skipped).
    """
    if path.is_dir() and os.name != "posix":
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_quietly(path: Path) -> None:
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    except FileNotFoundError:
        pass
    except OSError as exc:  # pragma: no cover - depends on the platform
        _log.warning("could not remove temporary %s: %s", path, exc)


@contextlib.contextmanager
def _atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    final = Path(path)
    parent = final.parent
    if not parent.is_dir():
        raise RovlabError(
            f"cannot write {final}: directory {parent} does not exist; create it first"
        )
    if final.is_dir():
        raise RovlabError(f"cannot write {final}: a directory of that name exists")
    tmp = _temp_sibling(final)
    try:
        yield tmp
        if not tmp.exists():
            raise RovlabError(
                f"writing {final} failed: the writer returned without creating the temporary "
                f"file {tmp.name}; it must write to the path it is given"
            )
        _fsync(tmp)
        os.replace(tmp, final)
    except BaseException:
        _remove_quietly(tmp)
        raise
    _fsync(parent)


def atomic_write(
    path: str | os.PathLike[str], writer: Callable[[Path], T] | None = None
) -> Any:
    """Write a file atomically: all of it under its final name, or nothing.

    Parameters
    ----------
    path : str or path-like
        Final file name.  Its directory must exist.  An existing file is replaced only after the
        writer has finished without error.
    writer : callable, optional
        ``writer(tmp_path)`` must create and fill the file ``tmp_path`` (a :class:`pathlib.Path`
        in the same directory as ``path``, with the same suffix).  If omitted, ``atomic_write``
        returns a context manager that yields ``tmp_path`` instead (see Examples).

    Returns
    -------
    pathlib.Path or context manager
        With a ``writer``: the final path.  Without: a context manager yielding the temporary
        path; the file is moved into place when the ``with`` block ends without an exception.

    Raises
    ------
    RovlabError
        The directory does not exist, ``path`` is a directory, or the writer did not create the
        temporary file.  Any exception of the writer propagates unchanged; in every failure case
        the temporary file is removed and an old file under ``path`` is left untouched.

    Examples
    --------
    >>> atomic_write("out.nc", lambda tmp: dataset.to_netcdf(tmp))  # doctest: +SKIP
    >>> with atomic_write("fig.png") as tmp:  # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    if writer is None:
        return _atomic_path(path)
    with _atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def atomic_write_text(
    path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8"
) -> Path:
    """Write ``text`` to ``path`` atomically, byte for byte (no newline translation).

    Parameters
    ----------
    path : str or path-like
        Final file name; its directory must exist.
    text : str
        The complete file content.
    encoding : str, default "utf-8"
        Text encoding.

    Returns
    -------
    pathlib.Path
        The final path.
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be str, not {type(text).__name__}")

    def _write(tmp: Path) -> None:
        with open(tmp, "w", encoding=encoding, newline="") as fh:
            fh.write(text)

    return atomic_write(path, _write)


def _jsonable(obj: Any, where: str) -> Any:
    """Convert numpy values to plain Python and reject non-finite floats, naming their place."""
    if isinstance(obj, np.ndarray):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj.tolist())]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise RovlabError(
                f"cannot write JSON: {where} is {obj!r}; JSON has no NaN or infinity — "
                "replace it with null (None) or a string before writing"
            )
        return obj
    if obj is None or isinstance(obj, (str, bool, int)):
        return obj
    if isinstance(obj, Mapping):
        out = {}
        for key, value in obj.items():
            if isinstance(key, np.generic):
                key = key.item()
            if not isinstance(key, (str, int)) or isinstance(key, bool):
                raise RovlabError(
                    f"cannot write JSON: key {key!r} in {where} is a "
                    f"{type(key).__name__}; JSON object keys must be strings"
                )
            skey = str(key)
            if skey in out:
                raise RovlabError(f"cannot write JSON: key {skey!r} appears twice in {where}")
            out[skey] = _jsonable(value, f"{where}.{skey}")
        return out
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise RovlabError(
        f"cannot write JSON: {where} is a {type(obj).__name__}, which has no JSON form; "
        "convert it to numbers, strings, lists or dicts first"
    )


def atomic_write_json(path: str | os.PathLike[str], obj: Any, indent: int | None = 2, *, plain: bool = False) -> Path:
    """Write ``obj`` as JSON atomically (sorted keys, indent 2, trailing newline).

    numpy scalars become Python numbers, numpy arrays nested lists, path objects strings.  The
    output is deterministic, so two runs with equal content give byte-identical files.

    Parameters
    ----------
    path : str or path-like
        Final file name; its directory must exist.
    obj : object
        dicts (string or integer keys), lists, tuples, str, int, float, bool, None, numpy
        scalars and arrays.
    indent : int or None
        None writes one line, with the C encoder: ten times faster on a large file (the
        summary of a 10,000-case campaign: 38 MB indented, 6 s), as deterministic.
    plain : bool, default False
        ``obj`` is known to be plain JSON: skip the checking walk (`json_text`).

    Returns
    -------
    pathlib.Path
        The final path.

    Raises
    ------
    RovlabError
        ``obj`` holds NaN or infinity, or a value with no JSON form; the message gives its place
        (``$.metrics.iae[3]``).  Nothing is written then.
    """
    return atomic_write_text(path, json_text(obj, indent, plain=plain))


def json_text(obj: Any, indent: int | None = 2, *, plain: bool = False) -> str:
    """The text `atomic_write_json` writes for ``obj`` (sorted keys, trailing newline).

    Parameters
    ----------
    obj : object
        As `atomic_write_json`.
    indent : int or None
        As `atomic_write_json`.
    plain : bool, default False
        ``obj`` is already plain JSON (dicts with string keys, lists, str, int, float, bool,
        None: a record rovlab built itself, e.g. a sweep's case record): encoded at once, without
        the checking walk that converts numpy values and names a bad value's place (half the time
        of a small record).  Anything the encoder refuses (a numpy value, NaN) still goes
        through the walk, so the result, or the error, is the same as without ``plain``, for
        string keys: the encoder writes a None, bool or number key as a string where the walk
        refuses it.

    Raises
    ------
    RovlabError
        As `atomic_write_json`.
    """
    if plain:
        try:
            return json.dumps(obj, sort_keys=True, indent=indent, allow_nan=False, ensure_ascii=False) + "\n"
        except (TypeError, ValueError):
            pass  # not plain after all: the walk below converts it or names the offending value
    text = json.dumps(_jsonable(obj, "$"), sort_keys=True, indent=indent, allow_nan=False, ensure_ascii=False)
    return text + "\n"


def _syncfs(folder: Path) -> bool:
    """Flush the one file system that holds ``folder`` (Linux ``syncfs(2)``), True if done.
    Unlike ``sync(2)`` it does not wait for other file systems (a hung network mount elsewhere)."""
    import ctypes

    try:
        fn = ctypes.CDLL(None, use_errno=True).syncfs
    except (OSError, AttributeError):
        return False
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return False
    try:
        return fn(fd) == 0
    finally:
        os.close(fd)


def _flush_to_disk(folder: Path, paths: list[Path]) -> None:
    """Make the content of the files ``paths`` in ``folder`` durable: one ``syncfs`` of the
    folder's file system where the OS has it (one flush for a batch of files instead of one
    ``fsync`` each: a sweep writes thousands of small case files), else an ``fsync`` per file."""
    if not paths or (sys.platform.startswith("linux") and _syncfs(folder)):
        return
    for p in paths:
        _fsync(p)


def _relative_name(rel: str) -> str:
    """``rel`` as a plain relative file name inside the folder (``a//b`` and ``./a/b`` are
    ``a/b``); an absolute name, ``..`` or an empty name is refused."""
    from pathlib import PurePosixPath

    q = PurePosixPath(str(rel).replace("\\", "/"))
    if q.is_absolute() or not q.parts or ".." in q.parts:
        raise RovlabError(f"cannot write {rel!r}: a file name inside the folder is needed (relative, no '..')")
    return q.as_posix()


def atomic_write_many(folder: str | os.PathLike[str], files: Mapping[str, str | bytes]) -> dict[str, "FileRecord"]:
    """Write several files atomically, as `atomic_write` does one: each is complete under its
    final name or absent, with one flush to the disk for all of them.

    Every file is first written to its temporary sibling, then all are flushed to the disk
    together (`_flush_to_disk`), then each is moved into place and the directories are flushed:
    a power cut at any point leaves each final name with its old content, absent, or complete.

    Parameters
    ----------
    folder : path
        The folder the names are relative to.
    files : mapping
        ``relative name -> content`` (str is written as UTF-8, byte for byte).  Each name's
        directory must exist.  Names are normalised (``a//b`` is ``a/b``); two names of one file,
        an absolute name or ``..`` are refused.

    Returns
    -------
    dict
        ``relative name -> FileRecord`` (size, SHA-256 of the content, stat identity), so the
        caller can list them in a manifest without reading them back.

    Raises
    ------
    RovlabError
        A bad or repeated name, a directory that does not exist, or a name that is a directory:
        checked before anything is written.
    OSError
        As the OS raises it (disk full, read-only).  The files complete before it are moved into
        place (a disk that fills keeps what fitted) when it happens while writing, and the files
        in place either way are listed in the exception's ``written`` attribute (the mapping this
        function returns).  In every failure, Ctrl-C included, the temporary files not moved into
        place are removed.
    """
    folder = Path(folder)
    staged: list[tuple[str, Path, Path, bytes]] = []
    parents: set[Path] = set()
    names: set[str] = set()
    for rel, data in files.items():
        name = _relative_name(rel)
        final = folder / name
        if name in names:
            raise RovlabError(f"cannot write {final} twice in one batch ({rel!r} names it again)")
        names.add(name)
        if final.parent not in parents:
            if not final.parent.is_dir():
                raise RovlabError(f"cannot write {final}: directory {final.parent} does not exist; create it first")
            parents.add(final.parent)
        if final.is_dir():
            raise RovlabError(f"cannot write {final}: a directory of that name exists")
        staged.append((name, final, _temp_sibling(final), data.encode("utf-8") if isinstance(data, str) else bytes(data)))
    done: dict = {}

    def commit(complete: list) -> None:
        """Flush the complete temporaries, then move them into place: each final name holds
        its old content or the new one, whole, whenever the power goes."""
        _flush_to_disk(folder, [s[2] for s in complete])
        try:
            for name, final, tmp, data in complete:
                os.replace(tmp, final)
                done[name] = FileRecord(len(data), hashlib.sha256(data).hexdigest(), _ident(os.lstat(final)))
        finally:
            for parent in {s[1].parent for s in complete if s[0] in done}:
                _fsync(parent)

    written = 0
    try:
        for _, _, tmp, data in staged:
            try:
                with open(tmp, "xb") as fh:
                    fh.write(data)
            except OSError:
                commit(staged[:written])  # what fitted is kept
                raise
            written += 1
        commit(staged)
    except OSError as exc:
        exc.written = dict(done)
        raise
    finally:
        for name, _, tmp, _ in staged:
            if name not in done:
                _remove_quietly(tmp)
    return done


# ====================================================================================== folders
#
# An output folder (``--out DIR``) carries a manifest, the file `OUTPUT_MARKER`: the command kind
# that wrote it and every file it wrote with its size and SHA-256.  The manifest is what lets a
# later run tell rovlab's files from anybody else's: a folder is replaced only when every entry in
# it is a file rovlab wrote there for the same kind of command, unchanged; anything else is named
# and refused, or, with ``overwrite``, kept (moved into the new folder).  Only files proven to be
# rovlab's (listed, same size, same hash) are ever deleted.

OUTPUT_MARKER = ".rovlab-output"
#: the manifest format (the ``rovlab_output`` field)
MANIFEST_FORMAT = 1
#: entries of a JSON file beyond which rovlab writes it on one line, with the C encoder (a 10,000-case
#: sweep's summary: 38 MB indented took 6 s in Python's indenting encoder)
COMPACT_ENTRIES = 1000
#: entries a message names before "and N more"
SHOWN = 5

#: the command kinds the CLI writes (messages name them as `rovlab KIND`)
COMMAND_KINDS = ("simulate", "linearize", "analyze", "reproduce", "sweep")
#: the kind of a folder written through the Python API without one
DEFAULT_KIND = "output"

NOT_WRITTEN = "not written by rovlab"
CHANGED = "changed since rovlab wrote it"
ADDED_DURING_RUN = "added while rovlab ran"
CHANGED_DURING_RUN = "changed while rovlab ran"
FOREIGN_FOLDER = "a folder rovlab did not write"
FOREIGN_LINK = "a link rovlab did not write"
FOREIGN_SPECIAL = "not a regular file"

#: errno -> the cause a message gives
_FAULTS = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EBUSY: "the folder is busy (a mount point, or in use)",
    errno.EXDEV: "it is on another file system (a mount point?)",
    errno.EIO: "input/output error",
    errno.ENAMETOOLONG: "the name is too long",
    errno.EMFILE: "too many open files",
}


class FileRecord(NamedTuple):
    """A file as the manifest lists it, and the stat identity it had when it was hashed."""

    size: int
    sha256: str
    ident: tuple = ()


@dataclass
class Manifest:
    """The content of a folder's `OUTPUT_MARKER` (see the module notes)."""

    kind: str
    state: str
    files: dict
    dirs: frozenset
    pid: int | None = None
    host: str | None = None


@dataclass
class OutputSurvey:
    """What an output folder holds, judged against its manifest.

    Attributes
    ----------
    path : pathlib.Path
        The folder.
    exists : bool
        Whether it exists (a directory).
    marker : str
        "absent", "legacy" (a marker without a manifest, from rovlab before manifests) or
        "manifest".
    kind : str or None
        The manifest's command kind.
    verified : dict
        Relative path (``/``-separated) -> `FileRecord` of every file the manifest lists that is
        present, the same size and the same SHA-256.
    foreign : dict
        Relative path -> why it is not rovlab's (`NOT_WRITTEN`, `CHANGED`, `FOREIGN_FOLDER`, ...);
        a folder holding nothing of rovlab's is one entry, its path ending in ``/``.
    dirs : set
        The folders rovlab made (relative paths) that are present.
    """

    path: Path
    exists: bool = False
    marker: str = "absent"
    kind: str | None = None
    verified: dict = field(default_factory=dict)
    foreign: dict = field(default_factory=dict)
    dirs: set = field(default_factory=set)
    manifest: Manifest | None = None

    @property
    def empty(self) -> bool:
        """Nothing in it but (at most) the marker."""
        return not self.verified and not self.foreign and not self.dirs

    def other_kind(self, kind: str) -> bool:
        """It holds a verified result of another command kind."""
        return bool(self.verified) and self.kind is not None and self.kind != kind


@dataclass
class OutputPolicy:
    """How the command line wants one output folder treated (see `output_policy`)."""

    path: Path
    kind: str
    overwrite: bool = False
    hint: str = "pass --overwrite"
    report: Callable[[str], None] | None = None
    #: set when the new folder is in place (an interrupt after that loses nothing)
    complete: bool = False
    #: what was kept, restored or removed, for the command's closing lines
    notes: list = field(default_factory=list)
    #: the folder as the first check saw it (before the work)
    survey: OutputSurvey | None = None


_POLICY: contextvars.ContextVar[OutputPolicy | None] = contextvars.ContextVar("rovlab_output_policy",
                                                                               default=None)


@contextlib.contextmanager
def output_policy(path, *, kind: str, overwrite: bool = False, hint: str = "pass --overwrite",
                  report: Callable[[str], None] | None = None) -> Iterator[OutputPolicy]:
    """Tell `check_output_directory` and `atomic_directory` how to treat the folder ``path``.

    The command line sets it around a command whose library code writes ``path`` itself
    (``rovlab reproduce``), so that code gets the command's kind and ``--overwrite`` without a
    parameter for each; it applies to ``path`` only (folders written inside the new result, such
    as a study's sweeps, are unaffected) and only inside the ``with`` block.

    Parameters
    ----------
    path : path
        The output folder.
    kind : str
        The command kind recorded in the manifest (`COMMAND_KINDS`).
    overwrite : bool
        Replace a folder that holds other files (they are kept, moved into the new result).
    hint : str
        How a refusal says to override it ("pass --overwrite").
    report : callable, optional
        ``report(text)`` for each note (a file kept, a stale temporary folder removed).

    Yields
    ------
    OutputPolicy
        Its ``complete`` becomes True once the new folder is in place.
    """
    pol = OutputPolicy(_final_path(path), kind, bool(overwrite), hint, report)
    token = _POLICY.set(pol)
    try:
        yield pol
    finally:
        _POLICY.reset(token)


def _policy_for(final: Path) -> OutputPolicy | None:
    pol = _POLICY.get()
    return pol if pol is not None and pol.path == final else None


def _note(text: str, pol: OutputPolicy | None) -> None:
    if pol is not None:
        pol.notes.append(text)
        if pol.report is not None:
            pol.report(text)
            return
    _log.warning("%s", text)


def _kind_words(kind: str | None) -> str:
    if kind in COMMAND_KINDS:
        return f"`rovlab {kind}`"
    return f"a {kind!r} run" if kind else "an unknown rovlab run"


# ------------------------------------------------------------------------------- interrupts
@contextlib.contextmanager
def _shielded() -> Iterator[None]:
    """Hold SIGINT / SIGTERM back for a few renames that must not be cut in two.

    A signal that arrives inside is delivered (to the handler that was installed before) when the
    block ends; outside the main thread, where handlers cannot be changed, this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list = []
    previous = {}

    def hold(signum, frame):
        got.append(signum)

    try:
        for s in _SIGNALS:
            try:
                previous[s] = signal.signal(s, hold)
            except (ValueError, OSError):  # pragma: no cover - not settable here
                pass
    except BaseException:
        # a signal between the two swaps ran the handler installed before (signal.signal runs
        # pending handlers first), which raised: the one already swapped is put back and the
        # interrupt goes on, as if it had come just before the block
        _put_back(previous)
        raise
    try:
        yield
    finally:
        _put_back(previous)
        for s in dict.fromkeys(got):
            h = previous.get(s)
            if callable(h):
                h(s, None)
            elif h == signal.SIG_DFL:
                if s == signal.SIGINT:
                    raise KeyboardInterrupt
                os.kill(os.getpid(), s)


_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s)


def _put_back(previous: dict) -> None:
    """Reinstall every handler of ``previous``.  A signal that arrives between two of them runs
    the one already put back, which may raise: the rest are put back all the same, then that
    interrupt is raised.  (Blocking the signals would not do: the kernel hands a process's
    signal to any thread that does not block it, and Python runs the handler anyway.)"""
    pending = None
    for s, h in previous.items():
        for _ in range(100):  # each attempt that raises consumed one pending signal
            try:
                signal.signal(s, h)
                break
            except (ValueError, OSError):  # pragma: no cover - not settable here
                break
            except BaseException as exc:  # noqa: B902 - the interrupt, kept for after
                pending = pending or exc
    if pending is not None:
        raise pending


# ------------------------------------------------------------------------------------ faults
def _fault_of(exc: BaseException) -> OSError | None:
    """The OSError behind ``exc`` (itself or its causes) whose errno is a fault of the disk or
    the folder (full, read-only, no permission, busy)."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno in _FAULTS:
            return e
        e = e.__cause__ or e.__context__
    return None


def _cause(err: OSError) -> str:
    return _FAULTS.get(err.errno, err.strerror or str(err))


def _disk_full(path: Path) -> bool:
    try:
        st = os.statvfs(_nearest_existing(path))
    except (OSError, AttributeError):
        return False
    free = st.f_bfree if _is_root() else st.f_bavail
    return free == 0


def _is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


def fault_error(exc: BaseException, final: Path, *, existed: bool, what: str = "the output folder",
                inside: Iterable[Path] = (), kept: str | None = None) -> RovlabError | None:
    """The one-message error for a disk fault met while writing ``final`` (None if ``exc`` is not
    one): the path, the cause and what became of the folder.

    A fault whose file is known and lies outside ``final`` and ``inside`` (a permission error
    reading some input, say) is not the folder's and gives None.
    """
    err = _fault_of(exc)
    if err is None:
        if isinstance(exc, RovlabError) or not (isinstance(exc, Exception) and _disk_full(final.parent)):
            return None
        cause, where = "no space left on the device", None
    else:
        cause, where = _cause(err), err.filename
        if where is not None and err.errno not in (errno.ENOSPC, errno.EDQUOT):
            roots = [os.fspath(r) for r in (final, *inside)]
            if not any(os.fspath(where) == r or os.fspath(where).startswith(r + os.sep) for r in roots):
                return None
    at = ""
    if where:
        at = f" (at {where})"
    if kept is None:
        kept = (f"{final} is as it was before the run" if existed else f"nothing was left at {final}")
    return RovlabError(f"cannot write {what} {final}: {cause}{at}; {kept}")


# ------------------------------------------------------------------------------------- paths
def _final_path(path) -> Path:
    """The absolute output folder a user's ``--out`` names (a link to a folder: the folder)."""
    p = Path(os.path.abspath(os.path.expanduser(os.fspath(path))))
    if p.is_symlink() and p.is_dir():
        p = p.resolve()
    return p


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _host_id() -> str:
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def _sibling(final: Path, kind: str) -> Path:
    return final.with_name(f".{final.name}-{_host_id()}-{os.getpid()}-{uuid.uuid4().hex[:8]}.{kind}")


_PROBE_RE = re.compile(r"^\.rovlab-probe-(?P<pid>\d+)-[0-9a-f]{8}$")
_SIBLING_RE = re.compile(r"^\.(?P<name>.+)-(?P<host>[0-9a-f]{8})-(?P<pid>\d+)-[0-9a-f]{8}\.(?P<kind>tmp|old)$")


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` (on this host) may still run; unknown counts as alive."""
    if pid == os.getpid():
        return True
    if os.name != "posix":  # os.kill(pid, 0) would end the process on Windows
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _probe(folder: Path) -> OSError | None:
    """Create and remove a hidden folder in ``folder``: the error a write there would meet."""
    probe = folder / f".rovlab-probe-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    with _shielded():  # an interrupt between the two would leave the probe behind
        try:
            os.mkdir(probe)
        except OSError as exc:
            return exc
        try:
            os.rmdir(probe)
        except OSError:  # pragma: no cover
            pass
    return None


def _check_path(final: Path, in_place: bool) -> None:
    """The checks of an output path that need no survey of its content (see
    `check_output_directory`)."""
    try:
        cwd = Path.cwd().resolve()
    except OSError:  # the current folder was deleted: nothing to protect
        cwd = None
    if not final.name:
        raise InputError(f"cannot use {final} as an output folder: name a sub-folder")
    real = final.resolve()
    if cwd is not None and (real == cwd or real in cwd.parents):
        raise InputError(f"cannot use {final} as the output folder: it is the current folder "
                         "(or holds it), which rovlab cannot replace; name a sub-folder")
    if os.path.lexists(final) and not final.is_dir():
        raise InputError(f"cannot create the output folder {final}: a file (or a link to nothing) of that "
                         "name exists")
    anc = _nearest_existing(final.parent)
    if not anc.is_dir():
        raise InputError(f"cannot create the output folder {final}: {anc} is a file, not a folder")
    if not in_place and final.is_dir() and os.path.ismount(final):
        raise InputError(
            f"cannot use the output folder {final}: it is a mount point, and rovlab puts a new "
            f"result in place by renaming a complete folder onto it, which a mount point does not "
            f"allow; use a folder inside it (e.g. {final / 'run'})")
    where = final if (in_place and final.is_dir()) else (final.parent if final.parent.is_dir() else anc)
    err = _probe(where)
    if err is not None:
        raise RovlabError(f"cannot write the output folder {final}: {_cause(err)} in {where}; "
                          "choose a folder you can write to") from None
    if final.is_dir() and not in_place and not os.access(final, os.W_OK | os.X_OK):
        raise RovlabError(f"cannot replace the output folder {final}: permission denied "
                          f"(the folder is not writable, so its files cannot be removed)")
    if _disk_full(where):
        raise RovlabError(f"cannot write the output folder {final}: no space left on the device "
                          f"that holds {where}")


# ---------------------------------------------------------------------------------- manifest
def _read_marker(folder: Path) -> tuple[str, Manifest | None]:
    """("absent" | "legacy" | "manifest", the manifest)."""
    p = folder / OUTPUT_MARKER
    try:
        if p.is_symlink() or not p.is_file():
            return ("absent", None) if not p.exists() and not p.is_symlink() else ("legacy", None)
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return "legacy", None
    try:
        d = json.loads(text)
    except ValueError:
        return "legacy", None
    if not isinstance(d, dict) or d.get("rovlab_output") != MANIFEST_FORMAT:
        return "legacy", None
    files = {}
    for rel, rec in (d.get("files") or {}).items():
        if isinstance(rec, dict) and isinstance(rec.get("size"), int) and isinstance(rec.get("sha256"), str):
            files[str(rel)] = FileRecord(rec["size"], rec["sha256"])
    dirs = frozenset(str(x) for x in (d.get("dirs") or ()) if isinstance(x, str))
    pid = d.get("pid") if isinstance(d.get("pid"), int) else None
    return "manifest", Manifest(str(d.get("kind") or DEFAULT_KIND), str(d.get("state") or "complete"), files,
                                dirs, pid, d.get("host") if isinstance(d.get("host"), str) else None)


def read_manifest(folder) -> Manifest | None:
    """The manifest of an output folder, or None (no marker, or a marker from before manifests)."""
    return _read_marker(Path(folder))[1]


def _ident(st: os.stat_result) -> tuple:
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def hash_files(folder, rels, known: Mapping[str, FileRecord] | None = None) -> dict[str, FileRecord]:
    """`FileRecord` of each regular file ``folder/rel`` (those missing or not regular are left
    out); a file whose stat identity equals its record in ``known`` is not read again."""
    folder = Path(folder)
    out = {}
    for rel in rels:
        p = folder / rel
        try:
            st = os.lstat(p)
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode):
            continue
        ident = _ident(st)
        k = (known or {}).get(rel)
        if k is not None and k.ident == ident:
            out[rel] = k
            continue
        try:
            out[rel] = FileRecord(st.st_size, _sha256(p), ident)
        except OSError:
            continue
    return out


def _manifest_doc(kind: str, files: Mapping[str, FileRecord], dirs, state: str) -> dict:
    import rovlab

    return {"rovlab_output": MANIFEST_FORMAT, "kind": kind, "state": state,
            "rovlab_version": rovlab.__version__, "pid": os.getpid(), "host": socket.gethostname(),
            "written": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "note": "written by rovlab: the files it wrote here, so a later run can tell them from yours",
            "files": {rel: {"size": r.size, "sha256": r.sha256} for rel, r in sorted(files.items())},
            "dirs": sorted(dirs)}


def write_manifest(folder, kind: str, files: Mapping[str, FileRecord], dirs=(), *, state: str = "complete"
                   ) -> Path:
    """Write (atomically) the manifest of ``folder``: ``kind`` and the files rovlab wrote there
    (on one line beyond `COMPACT_ENTRIES` files: a sweep's manifest is rewritten every few seconds)."""
    return atomic_write_json(Path(folder) / OUTPUT_MARKER, _manifest_doc(kind, files, dirs, state),
                             indent=2 if len(files) <= COMPACT_ENTRIES else None, plain=True)


def _walk_written(root: Path) -> tuple[list[str], list[str]]:
    """Every regular file and folder under ``root`` (relative, ``/``-separated), the marker
    excluded: what a new result holds."""
    files, dirs = [], []
    for dirpath, dirnames, filenames in os.walk(root):
        rel = os.path.relpath(dirpath, root)
        pre = "" if rel == "." else rel.replace(os.sep, "/") + "/"
        dirs += [pre + d for d in dirnames]
        files += [pre + f for f in filenames if not (pre == "" and f == OUTPUT_MARKER)]
    return files, dirs


def survey_output(path, *, known: Mapping[str, FileRecord] | None = None,
                  before: OutputSurvey | None = None, dirs: Iterable[str] = ()) -> OutputSurvey:
    """Judge every entry of the folder ``path`` against its manifest (see `OutputSurvey`).

    ``known`` saves hashing files whose stat identity is unchanged.  With ``before`` (a survey
    of the same folder taken earlier), entries it did not see are `ADDED_DURING_RUN` and
    verified files that no longer verify `CHANGED_DURING_RUN`.  ``dirs``: sub-folders to judge
    entry by entry even if the manifest does not list them (a sweep's ``cases``), instead of as
    one foreign folder.
    """
    final = Path(path)
    s = OutputSurvey(final)
    if not final.is_dir():
        s.exists = final.exists()
        return s
    s.exists = True
    s.marker, man = _read_marker(final)
    s.manifest = man
    listed = man.files if man else {}
    if man:
        s.kind = man.kind
    known = dict(known or {})
    if before is not None:
        known.update(before.verified)
    prefixes = (set(man.dirs) if man else set()) | set(dirs)
    for rel in listed:
        parts = rel.split("/")
        prefixes.update("/".join(parts[:i]) for i in range(1, len(parts)))

    def why(rel: str, reason: str) -> str:
        if before is None:
            return reason
        if rel in before.foreign:
            return before.foreign[rel]
        return CHANGED_DURING_RUN if rel in before.verified else ADDED_DURING_RUN

    def visit(d: Path, pre: str) -> None:
        try:
            entries = list(os.scandir(d))
        except OSError as exc:
            s.foreign[pre or "."] = f"cannot be read ({exc.strerror})"
            return
        for de in entries:
            rel = pre + de.name
            if not pre and de.name == OUTPUT_MARKER:
                continue
            if de.is_symlink():
                s.foreign[rel] = why(rel, FOREIGN_LINK)
            elif de.is_dir(follow_symlinks=False):
                if rel in prefixes:
                    s.dirs.add(rel)
                    visit(Path(de.path), rel + "/")
                else:
                    s.foreign[rel + "/"] = why(rel + "/", FOREIGN_FOLDER)
            elif de.is_file(follow_symlinks=False):
                rec = listed.get(rel)
                if rec is None:
                    s.foreign[rel] = why(rel, NOT_WRITTEN)
                    continue
                got = hash_files(d, [de.name], {de.name: known[rel]} if rel in known else None).get(de.name)
                if got is not None and got.size == rec.size and got.sha256 == rec.sha256:
                    s.verified[rel] = got
                else:
                    s.foreign[rel] = why(rel, CHANGED)
            else:
                s.foreign[rel] = why(rel, FOREIGN_SPECIAL)

    visit(final, "")
    return s


def describe(entries: Mapping[str, str] | Iterable[str], limit: int = SHOWN) -> str:
    """``"a.txt, b/ (not written by rovlab); c.csv (changed since rovlab wrote it) and 3 more"``:
    the first ``limit`` entries by name, grouped by their reason."""
    items = list(entries.items()) if isinstance(entries, Mapping) else [(e, None) for e in entries]
    items.sort(key=lambda kv: kv[0])
    groups: dict = {}
    for k, v in items[:limit]:
        groups.setdefault(v, []).append(k)
    text = "; ".join(", ".join(names) + (f" ({reason})" if reason else "") for reason, names in groups.items())
    if len(items) > limit:
        text += f" and {len(items) - limit} more"
    return text


def _refusal(final: Path, kind: str, s: OutputSurvey, hint: str, *, during_run: bool = False) -> InputError:
    if during_run:
        return InputError(
            f"the output folder {final} changed while rovlab ran: {describe(s.foreign)}; the new "
            f"result was not moved into place and {final} is as it was (nothing was deleted); run "
            f"again with another folder, or {hint} to put the result there and keep those files")
    parts = []
    if s.other_kind(kind):
        parts.append(f"it holds the result of {_kind_words(s.kind)}, not of {_kind_words(kind)} "
                     f"({len(s.verified)} files: {describe(sorted(s.verified))})")
    if s.foreign:
        parts.append(("and " if parts else "it holds ") + "what rovlab did not write: " + describe(s.foreign))
    return InputError(
        f"cannot replace the output folder {final}: " + " ".join(parts) + "; rovlab replaces its "
        f"output folders whole, so it stops here, before any work; choose another folder, or "
        f"{hint} to replace rovlab's files (the others are kept: moved into the new result)")


# ------------------------------------------------------------------------------ keep / remove
def _kept_name(dest: Path) -> Path:
    """``result.csv`` -> ``result.kept.csv`` (``result.kept2.csv``, ... if taken)."""
    is_dir_name = not dest.suffix or dest.is_dir()
    stem, suffix = (dest.name, "") if is_dir_name else (dest.stem, dest.suffix)
    for i in range(1, 10_000):
        cand = dest.with_name(f"{stem}.kept{'' if i == 1 else i}{suffix}")
        if not os.path.lexists(cand):
            return cand
    raise RovlabError(f"cannot find a free name beside {dest}")  # pragma: no cover


def move_entries(src_root: Path, dest_root: Path, rels: Iterable[str]) -> tuple[dict, dict]:
    """Move each entry ``src_root/rel`` to ``dest_root/rel`` (renamed ``*.kept*`` if that name is
    taken; never replacing anything).  Returns ({rel: new rel}, {rel: error})."""
    moved, failed = {}, {}
    for rel in sorted(rels, key=lambda r: (r.count("/"), r)):
        clean = rel.rstrip("/")
        src = src_root / clean
        if not os.path.lexists(src):
            continue
        dest = dest_root / clean
        try:
            dest.parent.mkdir(parents=True, exist_ok=True)
            if os.path.lexists(dest):
                dest = _kept_name(dest)
            os.rename(src, dest)
        except OSError as exc:
            failed[rel] = exc.strerror or str(exc)
            continue
        new = dest.relative_to(dest_root).as_posix() + ("/" if rel.endswith("/") else "")
        moved[rel] = new
    return moved, failed


def _remove_empty_dirs(root: Path, keep_root: bool = True) -> None:
    for dirpath, dirnames, filenames in os.walk(root, topdown=False):
        if keep_root and Path(dirpath) == root:
            continue
        try:
            os.rmdir(dirpath)
        except OSError:
            pass


def remove_verified(folder: Path, survey: OutputSurvey) -> None:
    """Delete the files `survey` verified (checked once more just before), then empty folders."""
    for rel, rec in survey.verified.items():
        p = folder / rel
        try:
            st = os.lstat(p)
        except OSError:
            continue
        if rec.ident and _ident(st) != rec.ident:
            continue  # touched since it was verified: not ours to delete any more
        try:
            p.unlink()
        except OSError as exc:  # pragma: no cover - depends on the platform
            _log.warning("could not remove %s: %s", p, exc)
    for rel in sorted(survey.dirs, key=lambda r: -r.count("/")):
        try:
            os.rmdir(folder / rel)
        except OSError:
            pass


def _kept_note(final: Path, moved: Mapping[str, str], failed: Mapping[str, str], where: Path) -> str | None:
    parts = []
    if moved:
        shown = {new: (f"was {old}" if new != old else None) for old, new in moved.items()}
        parts.append(f"kept {len(moved)} entr{'y' if len(moved) == 1 else 'ies'} rovlab did not write in "
                     f"{final}: {describe(shown)}")
    if failed:
        parts.append(f"could not move {describe(failed)}; they are in {where}")
    return "; ".join(parts) or None


def _retire(backup: Path, final: Path, known: Mapping[str, FileRecord] | None, pol: OutputPolicy | None) -> None:
    """Dispose of the previous folder, renamed to ``backup`` once the new one is at ``final``:
    whatever rovlab did not write moves into ``final``, rovlab's own files are deleted, the
    marker last (so a run killed half-way leaves a folder the next run still recognises)."""
    s = survey_output(backup, known=known)
    moved, failed = move_entries(backup, final, s.foreign)
    note = _kept_note(final, moved, failed, backup)
    if note:
        _note(note, pol)
    remove_verified(backup, s)
    if not failed:
        try:
            (backup / OUTPUT_MARKER).unlink()
        except OSError:
            pass
    _remove_empty_dirs(backup, keep_root=False)
    if backup.exists():
        _log.warning("could not remove the previous output %s entirely; what is left there is yours", backup)


# ------------------------------------------------------------------- stale temporary siblings
def recover_siblings(final, pol: OutputPolicy | None = None) -> list[str]:
    """Clear up after a run on ``final`` that was killed (SIGKILL, power cut): its hidden
    temporary sibling (``.NAME-HOST-PID-TOKEN.tmp``) is removed, a previous folder it had moved
    aside (``....old``) is put back or retired.  Only siblings named so by this host, whose
    process is gone and which hold rovlab's marker (or nothing), are touched.  Returns notes."""
    final = Path(final)
    parent = final.parent
    notes: list[str] = []
    if not parent.is_dir():
        return notes
    try:
        names = os.listdir(parent)
    except OSError:
        return notes
    me = _host_id()
    for name in names:  # the probe folder of a check cut short (killed between mkdir and rmdir)
        pm = _PROBE_RE.match(name)
        if pm and not _pid_alive(int(pm["pid"])):
            try:
                os.rmdir(parent / name)
            except OSError:
                pass
    for name in sorted(names, key=lambda n: n.endswith(".tmp")):  # .old first: restore before clearing
        m = _SIBLING_RE.match(name)
        if not m or m["name"] != final.name or m["host"] != me or _pid_alive(int(m["pid"])):
            continue
        p = parent / name
        if p.is_symlink() or not p.is_dir():
            continue
        status, man = _read_marker(p)
        # "empty" counts the marker's own half-written temporary file as nothing: a run killed
        # between the mkdir and the marker's rename leaves only that (the folder's name already
        # proves this host's dead process made it, and rovlab made that file)
        marker = Path(OUTPUT_MARKER)
        with os.scandir(p) as entries:
            empty = all(_is_temp_sibling(e.name, marker) for e in entries)
        # a .tmp holds only what the run wrote (proven by its marker naming the process); a .old
        # is the folder the run was replacing: put back, or retired (which deletes only files
        # its manifest proves rovlab's and moves everything else into the folder)
        if m["kind"] == "tmp":
            ours = empty or (man is not None and man.pid == int(m["pid"]))
            if not ours:
                _log.warning("left %s: it looks like a temporary rovlab folder but holds no rovlab marker "
                             "of its process", p)
                continue
            with _shielded():
                _remove_quietly(p)
            notes.append(f"removed {p}, the unfinished output of a rovlab run (pid {m['pid']}) that was "
                         "killed")
        else:
            with _shielded():
                if not final.exists():
                    os.replace(p, final)
                    notes.append(f"restored {final} from {p}, where a rovlab run (pid {m['pid']}) that was "
                                 "killed while replacing it had moved it")
                else:
                    _retire(p, final, None, pol)
                    notes.append(f"removed {p}, the previous output a killed rovlab run (pid {m['pid']}) had "
                                 "replaced (files rovlab did not write were moved into the folder)")
    for n in notes:
        _note(n, pol)
    return notes


# --------------------------------------------------------------------------------------- lock
#
# One run at a time writes an output folder.  Two runs on one --out would otherwise both pass the
# checks, both build a result and replace each other's (or a sweep's case files would be taken
# for a user's by the other run): the second is refused at once, naming the folder and the other
# run's pid.  We refuse rather than wait because a run can last hours, a waiting command looks
# hung, and the user who started two runs on one folder most likely meant two folders (git does
# the same with its index.lock).
#
# The lock is ``fcntl.flock`` on a hidden sibling file, ``.NAME.lock``, beside the folder (not on
# the folder itself: the folder is replaced by a rename, and a lock on the old one would not stop
# a run that opens the new one).  The kernel releases a flock when its process dies, however it
# dies, so a lock file left by a killed run is simply taken over by the next one; the file holds
# the pid and host of its run, for the message.  It is removed when the run ends.  Within one
# process the lock is re-entrant (the command line holds it from its first check to its last
# rename; the library's writers inside take it again).  Where flock does not exist (Windows)
# there is no lock.

#: what a lock file starts with (a file of that name without it is not rovlab's: never touched)
LOCK_HEADER = "rovlab output lock"


@dataclass
class _Lock:
    path: Path | None
    fd: int | None
    count: int = 1
    #: folders created so that the lock file has a place (removed again if empty at release)
    created: list = field(default_factory=list)
    #: the lock is on the folder itself (a sweep's mount point whose parent cannot be written)
    on_folder: bool = False


_LOCKS: dict[Path, _Lock] = {}
_LOCKS_GUARD = threading.Lock()


def lock_path(final) -> Path:
    """The lock file of the output folder ``final`` (``.NAME.lock`` beside it)."""
    final = _final_path(final)
    return final.with_name(f".{final.name}.lock")


def _holder(fd: int | None, final: Path) -> str:
    """`` (pid N on host H)`` of the run that holds the lock, read from the lock file (or, for a
    lock on the folder itself, from its manifest)."""
    pattern = re.escape(LOCK_HEADER) + r": pid (\d+) on (\S+)"
    m = None
    # the holder writes its pid just after its flock: a run refused in between reads an empty
    # file, so look again for a moment (microseconds in practice; 0.1 s at most)
    for attempt in range(11 if fd is not None else 0):
        if attempt:
            time.sleep(0.01)
        try:
            m = re.match(pattern, os.pread(fd, 200, 0).decode("utf-8", "replace"))
        except OSError:
            break
        if m:
            break
    if m:
        here = m[2] == socket.gethostname()
        return f" (pid {m[1]}{'' if here else ' on ' + m[2]})"
    man = read_manifest(final) if final.is_dir() else None
    if man is not None and man.pid and man.state in ("building", "running"):
        return f" (pid {man.pid})"
    return ""


def _busy(final: Path, who: str) -> InputError:
    return InputError(
        f"the output folder {final} is being written by another rovlab run{who}; one run at a time "
        f"writes a folder, so this one stops here, before any work; wait for that run to end, or "
        f"choose another folder")


def _acquire(final: Path, in_place: bool) -> _Lock:
    import fcntl

    path = lock_path(final)
    created: list[Path] = []
    for _ in range(20):  # a lock file removed by its run between our open and our flock: again
        try:
            if not final.parent.is_dir():
                _make_parents(final.parent, created)
            fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0),
                         0o644)
        except OSError as exc:
            if in_place and final.is_dir() and exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
                # a sweep into a mount point whose parent is not ours: lock the folder itself
                return _lock_folder(final)
            _remove_created(created)
            if exc.errno == errno.ELOOP:
                raise InputError(f"cannot lock the output folder {final}: {path} is a link, not rovlab's lock "
                                 "file; move it away") from None
            raise RovlabError(f"cannot lock the output folder {final}: {_cause(exc)} ({path})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            who = _holder(fd, final)
            os.close(fd)
            _remove_created(created)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _busy(final, who) from None
            raise RovlabError(f"cannot lock the output folder {final}: {_cause(exc)} ({path})") from None
        try:
            st, now = os.fstat(fd), os.lstat(path)
        except OSError:
            now = None
        if now is None or (st.st_dev, st.st_ino) != (now.st_dev, now.st_ino):
            os.close(fd)
            continue
        try:
            old = os.pread(fd, 200, 0).decode("utf-8", "replace")
        except OSError:
            old = ""
        if old and not old.startswith(LOCK_HEADER):
            os.close(fd)
            _remove_created(created)
            raise InputError(f"cannot lock the output folder {final}: {path} exists and is not rovlab's lock file "
                             "(rovlab keeps its lock there while a run writes the folder); move it away")
        try:  # best effort: the pid is for the other run's message only (a full disk may refuse it)
            # written, then cut to length: a reader never meets an emptied file
            data = f"{LOCK_HEADER}: pid {os.getpid()} on {socket.gethostname()}\n".encode()
            os.pwrite(fd, data, 0)
            os.ftruncate(fd, len(data))
        except OSError:
            pass
        return _Lock(path, fd, created=created)
    raise RovlabError(f"cannot lock the output folder {final}: its lock file {path} keeps being "  # pragma: no cover
                      "replaced")


def _lock_folder(final: Path) -> _Lock:
    import fcntl

    fd = os.open(final, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise _busy(final, _holder(None, final)) from None
    return _Lock(None, fd, on_folder=True)


def _release(lk: _Lock) -> None:
    if lk.path is not None and lk.fd is not None:
        # ours only: the file this descriptor locks (not one a later run made at that name)
        try:
            st, now = os.fstat(lk.fd), os.lstat(lk.path)
            if (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino):
                os.unlink(lk.path)
        except OSError:
            pass
    if lk.fd is not None:
        try:
            os.close(lk.fd)
        except OSError:  # pragma: no cover
            pass
    _remove_created(lk.created)


@contextlib.contextmanager
def output_lock(final_dir, *, in_place: bool = False) -> Iterator[Path]:
    """Hold the lock of the output folder ``final_dir`` for the ``with`` block (see the notes
    above this function in the source): refuse at once if another process holds it.

    Parameters
    ----------
    final_dir : path
        The output folder (it need not exist; missing parents are created for the lock file and
        removed again at the end if they are still empty).
    in_place : bool
        The caller writes into the folder itself (a sweep): where the folder's parent cannot be
        written (a mount point's), the lock is taken on the folder instead.

    Yields
    ------
    pathlib.Path
        The absolute folder path.

    Raises
    ------
    InputError
        Another run holds the lock: the message names the folder and that run's pid.  Or the
        lock file's name is taken by a file that is not rovlab's (it is named, and left alone).
    RovlabError
        The lock file cannot be created (a read-only or full disk, no permission).
    """
    final = _final_path(final_dir)
    try:
        import fcntl  # noqa: F401
    except ImportError:  # pragma: no cover - Windows: no lock
        yield final
        return
    lk = None
    try:
        with _LOCKS_GUARD:
            lk = _LOCKS.get(final)
            if lk is not None:
                lk.count += 1
            else:
                # shielded: an interrupt while the lock is taken would leave its file and the
                # folders made for it (a signal held here is delivered at the block's end, inside
                # this try, so the finally below releases what was taken)
                with _shielded():
                    lk = _LOCKS[final] = _acquire(final, in_place)
        yield final
    finally:
        if lk is not None:
            with _LOCKS_GUARD:
                lk.count -= 1
                if lk.count == 0:
                    _LOCKS.pop(final, None)
                    with _shielded():
                        _release(lk)


# ----------------------------------------------------------------------------------- checking
def check_output_directory(final_dir, *, kind: str | None = None, overwrite: bool | None = None,
                           in_place: bool = False, hold: contextlib.ExitStack | None = None) -> Path:
    """Check, before any work is done, that ``final_dir`` may be written as an output folder.

    Parameters
    ----------
    final_dir : path
        The output folder.
    kind : str, optional
        The command kind that will write it.  Given (or set for this path by `output_policy`),
        the folder's content is judged against its manifest: a new path, an empty folder or a
        folder whose every entry is a file rovlab wrote there for the same kind, unchanged,
        passes; anything else (files rovlab did not write, files changed since, a folder or link
        of someone else's, another command's result) is refused unless ``overwrite``.  Without a
        kind (the engine of a resumable sweep, which adds files and deletes none) only a folder
        with content but no rovlab marker is refused.
    overwrite : bool, optional
        Accept a folder that would be refused: rovlab's files in it will be replaced and the
        others kept (moved into the new result).  Default: the policy's, else False.
    in_place : bool
        The caller writes into the folder itself instead of replacing it (no mount-point check;
        the folder itself must be writable).
    hold : contextlib.ExitStack, optional
        Keep the folder's lock (`output_lock`) in this stack: the caller holds it until the
        stack closes, so no other run starts writing the folder between this check and the
        caller's last write.  Default: the lock is taken for the check only (which still refuses
        a folder another run is writing).

    Returns
    -------
    pathlib.Path
        The absolute folder path.

    Raises
    ------
    InputError
        The path cannot name an output folder (".", a file, under a file, a mount point), its
        content is refused (the message names the entries, up to `SHOWN`, then "and N more"),
        or another rovlab run is writing it (the message names the folder and that run's pid).
    RovlabError
        The folder cannot be written (read-only file system, no permission, a full disk).

    Notes
    -----
    It also clears up after a killed run on the same folder (`recover_siblings`).
    """
    final = _final_path(final_dir)
    pol = _policy_for(final)
    if kind is None and pol is not None:
        kind = pol.kind
    if overwrite is None:
        overwrite = pol.overwrite if pol is not None else False
    _check(final, kind, overwrite, in_place, pol, hold=hold)
    return final


def _check(final: Path, kind: str | None, overwrite: bool, in_place: bool, pol: OutputPolicy | None, *,
           hold: contextlib.ExitStack | None = None) -> OutputSurvey | None:
    """`check_output_directory` after its defaults are resolved; the survey it judged.  The
    folder's lock is held over the survey (and kept in ``hold`` if given)."""
    # without a kind the caller (a sweep's engine) writes in place: a mount point is fine
    _check_path(final, in_place or kind is None)
    # after the path checks (their messages name the path's own problem first), before the
    # survey: what is judged is then what no other run is changing
    if hold is not None:
        hold.enter_context(output_lock(final, in_place=in_place or kind is None))
        return _judge(final, kind, overwrite, in_place, pol)
    with output_lock(final, in_place=in_place or kind is None):
        return _judge(final, kind, overwrite, in_place, pol)


def _judge(final: Path, kind: str | None, overwrite: bool, in_place: bool, pol: OutputPolicy | None
           ) -> OutputSurvey | None:
    hint = pol.hint if pol is not None else "pass overwrite=True"
    recover_siblings(final, pol)
    if in_place:
        return None
    if kind is None:
        if final.is_dir() and _read_marker(final)[0] == "absent" and any(final.iterdir()):
            s = survey_output(final)
            raise InputError(f"the output folder {final} exists and holds files rovlab did not write "
                             f"({describe(s.foreign)}); choose a new folder or empty this one")
        return None
    # a second check in the same command (the writer's, after the command's own) tells what
    # appeared or changed since the first
    before = pol.survey if pol is not None else None
    s = survey_output(final, before=before)
    if (s.foreign or s.other_kind(kind)) and not overwrite:
        during = any(w in (ADDED_DURING_RUN, CHANGED_DURING_RUN) for w in s.foreign.values())
        raise _refusal(final, kind, s, hint, during_run=during)
    if pol is not None and pol.survey is None:
        pol.survey = s
    return s


# ---------------------------------------------------------------------------------- replacing
def _make_parents(folder: Path, created: list | None = None) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, outermost first (appended to
    ``created`` as they are made, so a run stopped half-way still knows them)."""
    created = [] if created is None else created
    missing = []
    p = folder
    while not p.exists():
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        os.mkdir(d)
        created.append(d)
    return created


def _remove_created(created: list[Path]) -> None:
    for d in reversed(created):
        try:
            os.rmdir(d)
        except OSError:
            break


@contextlib.contextmanager
def atomic_directory(final_dir, *, kind: str | None = None, overwrite: bool | None = None) -> Iterator[Path]:
    """Build an output folder under a temporary name and put it in place when complete.

    Parameters
    ----------
    final_dir : str or path-like
        The folder to create or replace.  Missing parent folders are created (and removed again
        if the run leaves nothing).
    kind : str, optional
        The command kind recorded in the manifest and required of a folder it replaces (default:
        the `output_policy` of this path, else `DEFAULT_KIND`).
    overwrite : bool, optional
        Replace a folder holding entries rovlab did not write, or another command's result; the
        entries rovlab did not write are kept (moved into the new folder, renamed ``NAME.kept.EXT``
        where the new result has a file of that name) and named in a note.

    Yields
    ------
    pathlib.Path
        A new, empty hidden sibling folder (``.NAME-HOST-PID-TOKEN.tmp``) to fill.

    Raises
    ------
    InputError
        The folder is refused (`check_output_directory`: its content, or another rovlab run is
        writing it), before the block runs; or something was added to it or changed in it while
        the block ran (checked again just before the new folder is moved into place), without
        ``overwrite``: then nothing is moved or deleted.
    RovlabError
        A disk fault (full, read-only, no permission, busy): one message with the path and the
        cause; nothing is left of the new folder and the old one is as it was.

    Notes
    -----
    When the block ends, rovlab hashes every file in the new folder and writes the manifest; then
    the old folder is renamed to a hidden ``.old`` sibling, the new one into place, and the old
    one is retired: entries rovlab did not write move into the new folder, rovlab's files are
    deleted.  The folder's lock (`output_lock`) is held from the first check until the old
    folder is retired.  SIGINT / SIGTERM are held back over these renames.  A run killed at any
    point leaves either the old folder or the new one at ``final_dir`` (between the two renames,
    microseconds, neither), plus hidden siblings the next run on the same folder puts right
    (`recover_siblings`).  If the block raises, the temporary folder is removed and the old
    folder is untouched.
    """
    final = _final_path(final_dir)
    pol = _policy_for(final)
    kind = kind or (pol.kind if pol is not None else DEFAULT_KIND)
    if overwrite is None:
        overwrite = pol.overwrite if pol is not None else False
    with contextlib.ExitStack() as held:  # the folder's lock, until the old folder is retired
        first = _check(final, kind, overwrite, False, pol, hold=held)
        yield from _build(final, kind, overwrite, pol, first)


def _build(final: Path, kind: str, overwrite: bool, pol: OutputPolicy | None, first: OutputSurvey):
    """The body of `atomic_directory` once the folder is checked and locked (a generator that
    yields the temporary folder once)."""
    hint = pol.hint if pol is not None else "pass overwrite=True"
    existed = first.exists
    created: list[Path] = []
    tmp = _sibling(final, "tmp")
    try:
        _make_parents(final.parent, created)
        os.mkdir(tmp)
        write_manifest(tmp, kind, {}, state="building")
    except BaseException as exc:  # an interrupt here too: nothing of the run may stay
        with _shielded():
            _remove_quietly(tmp)
            _remove_created(created)
        if not isinstance(exc, OSError):
            raise
        raise (fault_error(exc, final, existed=existed) or
               RovlabError(f"cannot create the output folder {final}: {exc.strerror or exc}")) from None
    try:
        yield tmp
    except BaseException as exc:
        with _shielded():
            _remove_quietly(tmp)
            _remove_created(created)
        err = fault_error(exc, final, existed=existed, inside=(tmp,)) if isinstance(exc, Exception) else None
        if err is not None:
            raise err from None
        raise
    backup: Path | None = None
    placed = False
    try:
        with _shielded():
            files, dirs = _walk_written(tmp)
            write_manifest(tmp, kind, hash_files(tmp, files), dirs)
            _fsync(tmp / OUTPUT_MARKER)
            now = survey_output(final, before=first)
            if (now.foreign or now.other_kind(kind)) and not overwrite:
                raise _refusal(final, kind, now, hint, during_run=True)
            if final.exists():
                backup = _sibling(final, "old")
                os.replace(final, backup)
            try:
                os.replace(tmp, final)
            except BaseException:
                if backup is not None:
                    os.replace(backup, final)
                    backup = None
                raise
            placed = True
            _fsync(final.parent)
            if pol is not None:
                pol.complete = True
            if backup is not None:
                _retire(backup, final, {**first.verified, **now.verified}, pol)
    except BaseException as exc:
        if not placed:
            with _shielded():
                _remove_quietly(tmp)
                if not final.exists():
                    _remove_created(created)
            err = fault_error(exc, final, existed=existed, inside=(tmp,)) if isinstance(exc, Exception) else None
            if err is not None:
                raise err from None
        raise
