"""Atomic file writing and output sets: a reader never sees a half-written file or a half-replaced set.

Single files go through a temporary file and ``os.replace`` (:func:`atomic_write_bytes`,
:class:`AtomicOutput`). A command's whole output is staged and put in place at the end:
:class:`OutputFolder` for a folder the command owns (swapped as a whole), :class:`OutputFiles`
for files in a folder shared with others. Output locations are checked before a command
computes anything (:func:`check_writable_dir`, :func:`check_writable_file`).
"""

from __future__ import annotations

import abc
import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # not on Windows: staging folders are then not locked
    fcntl = None  # type: ignore[assignment]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        _make_readable(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        _name_path(exc, path)
        raise
    return path


def _name_path(exc: BaseException, path: str | os.PathLike) -> None:
    """Give an ``OSError`` raised while writing ``path`` that path, if it names none (a full disk
    surfaces in ``write`` or ``fsync`` without a file name), so that the message can say where."""
    if isinstance(exc, OSError) and exc.filename is None:
        exc.filename = str(path)


def _make_readable(path: str | os.PathLike) -> None:
    """Give a temporary file the permissions a plain ``open(..., "w")`` would (mkstemp makes it 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


class AtomicOutput:
    """A temporary path that becomes ``path`` on success and vanishes on failure.

    For writers that want a file name (``imageio``, ``matplotlib``)::

        with AtomicOutput("run.mp4") as tmp:
            write_video(frames, tmp)
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.path.suffix, dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            try:
                with open(self.tmp, "rb+") as fh:
                    os.fsync(fh.fileno())  # a full disk shows here, before the file replaces the old one
                _make_readable(self.tmp)
                os.replace(self.tmp, self.path)
            except BaseException as err:
                self.tmp.unlink(missing_ok=True)
                _name_path(err, self.path)
                raise
        else:
            self.tmp.unlink(missing_ok=True)
            if exc is not None:
                _name_path(exc, self.path)


def atomic_save_png(fig: Any, path: str | os.PathLike, *, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG atomically (the figure stays open: closing a pyplot figure
    is the caller's business)."""
    with AtomicOutput(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return Path(path)


# ---------------------------------------------------------------------- output locations
def check_writable_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Raise ``OSError`` naming the path unless ``path`` is, or can be made, a writable folder.

    Checked before a command computes anything: ``path`` must not be a file, no ancestor may be
    a file, and the nearest existing ancestor must accept a new file. ``os.access`` alone does
    not answer that (it says yes to root on a read-only mount), so a probe file is created and
    removed there as well.

    Args:
        path: the folder a command will write into (path).
        flag: the option that named it, for the message.

    Returns:
        ``path`` as an absolute :class:`~pathlib.Path`.
    """
    target = Path(path).absolute()
    if target.exists() and not target.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{flag} needs a folder here, but this is a file", str(target))
    probe_dir = target
    while not probe_dir.exists():
        probe_dir = probe_dir.parent
    if not probe_dir.is_dir():
        raise NotADirectoryError(
            errno.ENOTDIR, f"{probe_dir} is a file, so no folder can be made under it", str(target)
        )
    if not os.access(probe_dir, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(probe_dir))
    try:
        fd, probe = tempfile.mkstemp(prefix=".softgrip-probe-", dir=probe_dir)
    except OSError as exc:
        raise type(exc)(exc.errno, exc.strerror, str(probe_dir)) from None
    os.close(fd)
    os.unlink(probe)
    return target


def check_writable_file(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Raise ``OSError`` unless ``path`` can be written as a file (it is not a folder, its folder is writable).

    Returns:
        ``path`` as an absolute :class:`~pathlib.Path`.
    """
    target = Path(path).absolute()
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, f"{flag} names a folder, not a file", str(target))
    check_writable_dir(target.parent, flag)
    return target


# ---------------------------------------------------------------------- output sets
STAGE_TAG = ".partial-"
"""Staging folders are named ``.<name>.partial-XXXX`` beside the target they will become."""

_COMPLETE = ".complete"
"""Marker a file-set stage gets once every file is in it: a stage with it is rolled forward."""


def _lock(folder: Path) -> int | None:
    """Hold an exclusive lock on ``folder`` for this process's life; None where flock is missing."""
    if fcntl is None:
        return None
    fd = os.open(folder, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd


def _held_by_live_process(folder: Path) -> bool:
    """True while the process that made the stage ``folder`` still runs (it holds the lock)."""
    if fcntl is None:
        return False
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def _stale_stages(parent: Path, name: str) -> list[Path]:
    """Staging folders of ``name`` in ``parent`` whose run has ended (killed: no process holds them)."""
    if not parent.is_dir():
        return []
    prefix = f".{name}{STAGE_TAG}"
    return [
        p for p in sorted(parent.iterdir()) if p.name.startswith(prefix) and p.is_dir() and not _held_by_live_process(p)
    ]


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    libc_name = ctypes.util.find_library("c")
    try:
        renameat2 = ctypes.CDLL(libc_name, use_errno=True).renameat2
    except (OSError, AttributeError, TypeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _link_tree(src: Path, dst: Path) -> None:
    """Copy the folder ``src`` to ``dst`` as hard links (a plain copy where links are refused)."""

    def link_or_copy(s: str, d: str) -> None:
        try:
            os.link(s, d)
        except OSError:
            shutil.copy2(s, d)

    shutil.copytree(src, dst, copy_function=link_or_copy)


class _StagedOutput(abc.ABC):
    """What the output sets share: :meth:`prepare` makes the stage (entering), :meth:`commit` puts
    it in place (leaving normally), :meth:`abort` removes it (leaving by an exception), and the
    stage's lock is held from the one to the other."""

    stage: Path | None
    _lock_fd: int | None

    @abc.abstractmethod
    def prepare(self) -> Path:
        """Check the destination and make the stage; returns the stage's path."""

    @abc.abstractmethod
    def commit(self) -> object:
        """Put the staged files in place."""

    @abc.abstractmethod
    def _final_dir(self) -> Path:
        """The folder the staged files end up in (for messages about them)."""

    def abort(self) -> None:
        """Remove the stage; no target is touched."""
        if self.stage is not None and self.stage.exists():
            shutil.rmtree(self.stage, ignore_errors=True)
        self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
        self.stage = None

    def __enter__(self) -> Path:
        return self.prepare()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            _name_final_path(exc, self.stage, self._final_dir())
            self.abort()


class OutputFolder(_StagedOutput):
    """A command's output folder, replaced as a whole: a reader sees the complete old set or the new one.

    Entering makes a staging folder ``.<name>.partial-XXXX`` beside the target (the command
    writes its files there) after checking the target: it must be writable (:func:`check_writable_dir`)
    and hold nothing but the command's own files, so that no file of the user's is ever deleted;
    staging folders of earlier killed runs are removed. Leaving normally moves the stage into
    place with one atomic exchange of the two folders (``renameat2``; where that is missing, two
    renames, and a run killed between them is repaired on the next run); leaving by an exception
    (a bad value, a full disk, Ctrl-C) removes the stage and the target is untouched.

    Args:
        target: the output folder (path).
        names: file and folder names the command writes there; a target holding anything else is
            refused (``ValueError``), as are a target that is a file or lies under one (``OSError``).
        keep: names among ``names`` that the command fills in the target itself while it runs
            (the FEM backend's sweeps and their checkpoints, which must survive a kill); they are
            carried into the new set.
        flag: the option that named the target, for messages.
        command: the command's name, for messages.
    """

    def __init__(
        self,
        target: str | os.PathLike,
        names: Iterable[str],
        *,
        keep: Iterable[str] = (),
        flag: str = "--out",
        command: str = "this command",
    ):
        self.target = Path(target).absolute()
        self.names = frozenset(names) | frozenset(keep)
        self.keep = tuple(keep)
        self.flag = flag
        self.command = command
        self.stage: Path | None = None
        self._lock_fd: int | None = None

    def _foreign(self) -> list[str]:
        if not self.target.is_dir():
            return []
        ours = self.names
        return sorted(
            e.name
            for e in self.target.iterdir()
            if e.name not in ours
            and not any(e.name.startswith(f".{n}.") or e.name.startswith(f".{Path(n).stem}.") for n in ours)
        )

    def _final_dir(self) -> Path:
        return self.target

    def prepare(self) -> Path:
        """Check the target, clear litter of killed runs, make the stage; returns the stage's path."""
        check_writable_dir(self.target, self.flag)
        self.target = self.target.resolve()
        parent, name = self.target.parent, self.target.name
        for old in _stale_stages(parent, f"{name}.old"):
            if not self.target.exists():  # killed between the two renames of the fallback commit
                os.rename(old, self.target)
        for stale in _stale_stages(parent, name) + _stale_stages(parent, f"{name}.old"):
            shutil.rmtree(stale, ignore_errors=True)
        foreign = self._foreign()
        if foreign:
            shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
            raise ValueError(
                f"{self.flag}={self.target} holds files that {self.command} does not write ({shown}): give a new "
                f"or empty folder, or one that {self.command} wrote, so that no other file is replaced"
            )
        parent.mkdir(parents=True, exist_ok=True)
        self.stage = Path(tempfile.mkdtemp(prefix=f".{name}{STAGE_TAG}", dir=parent))
        self._lock_fd = _lock(self.stage)
        _make_readable_dir(self.stage)
        return self.stage

    def commit(self) -> Path:
        """Put the staged set in place of the target; returns the target."""
        assert self.stage is not None, "commit() before prepare()"
        stage, target = self.stage, self.target
        for name in self.keep:
            if (target / name).is_dir() and not (stage / name).exists():
                _link_tree(target / name, stage / name)
        if not target.exists():
            os.rename(stage, target)
        elif _exchange(stage, target):
            shutil.rmtree(stage)  # the old set, now at the stage's name
        else:
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old{STAGE_TAG}", dir=target.parent))
            os.rmdir(old)
            os.rename(target, old)
            os.rename(stage, target)
            shutil.rmtree(old)
        self._release()
        return target


class OutputFiles(_StagedOutput):
    """A set of files in a folder shared with other files (sweep CSV + JSON sidecar, fitted files, assets).

    Entering checks the folder (:func:`check_writable_dir`) and makes a staging folder
    ``.<key>.partial-XXXX`` in it; the command writes its files there (subfolders allowed).
    Leaving normally marks the stage complete, then moves every staged file over its target
    (``os.replace``, one file at a time) and removes the stage. Leaving by an exception removes
    the stage and touches no target. A run killed before the mark leaves a stage that the next
    run removes; one killed while moving (a window of a few renames) leaves a marked stage that
    the next run finishes moving, so the set is never left mixed by a run that is repeated.

    Args:
        folder: where the files go (path).
        key: the stage's name (the set's main file name, e.g. ``free.csv``).
        flag: the option that named the folder or file, for messages.
        last: names of files moved in after all others (the file whose presence says the set is there).
    """

    def __init__(self, folder: str | os.PathLike, key: str, *, flag: str = "--out", last: Iterable[str] = ()):
        self.folder = Path(folder).absolute()
        self.key = key
        self.last = tuple(last)
        self.flag = flag
        self.stage: Path | None = None
        self._lock_fd: int | None = None

    def _final_dir(self) -> Path:
        return self.folder

    def prepare(self) -> Path:
        """Check the folder, finish or clear the stages of killed runs, make the stage; returns it."""
        check_writable_dir(self.folder, self.flag)
        self.folder.mkdir(parents=True, exist_ok=True)
        for stale in _stale_stages(self.folder, self.key):
            if (stale / _COMPLETE).exists():
                _move_files(stale, self.folder, self.last)
            shutil.rmtree(stale, ignore_errors=True)
        self.stage = Path(tempfile.mkdtemp(prefix=f".{self.key}{STAGE_TAG}", dir=self.folder))
        self._lock_fd = _lock(self.stage)
        return self.stage

    def commit(self) -> list[Path]:
        """Move the staged files over their targets; returns the targets."""
        assert self.stage is not None, "commit() before prepare()"
        atomic_write_bytes(self.stage / _COMPLETE, b"")
        moved = _move_files(self.stage, self.folder, self.last)
        shutil.rmtree(self.stage)
        self._release()
        return moved


def _move_files(stage: Path, folder: Path, last: tuple[str, ...] = ()) -> list[Path]:
    """Move every file under ``stage`` (but the marker) to the same relative path under ``folder``,
    the top-level files named in ``last`` at the end."""
    moved = []
    files = sorted(p for p in stage.rglob("*") if p.is_file() and p.name != _COMPLETE)
    files.sort(key=lambda p: p.parent == stage and p.name in last)  # stable: name order otherwise
    for src in files:
        dst = folder / src.relative_to(stage)
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)
        moved.append(dst)
    return moved


def _make_readable_dir(path: Path) -> None:
    """Give a staging folder the permissions a plain ``mkdir`` would (mkdtemp makes it 0700)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o777 & ~umask)


def _name_final_path(exc: BaseException | None, stage: Path | None, final: Path) -> None:
    """Make an ``OSError`` about a file in the staging folder name the file it was to become."""
    if not isinstance(exc, OSError) or stage is None or exc.filename is None:
        return
    try:
        exc.filename = str(final / Path(exc.filename).relative_to(stage))
    except (ValueError, TypeError):
        pass
