"""Output folders that a run owns: held by one process at a time, and written only inside.

A long command (``evaluate``, ``reproduce``, ``dataset``, ``houses generate``, ``train``) holds
its output folder under an OS file lock for its whole life (:func:`hold`), so that a second run
into the same folder stops at once and says which process holds it, instead of mixing its
records with the first's. The lock is ``flock`` on a hidden file in the folder, released by the
kernel when the process ends, however it ends, so a crash leaves no stale lock; the file is
removed on a normal exit. (POSIX systems: Linux and macOS. Where ``fcntl`` is missing, as on
Windows, the folder is not locked.)

Names read back from a folder's own records (a manifest's shard files) are resolved inside the
folder or refused (:func:`inside`), and a run's records are never written through a symbolic
link (:func:`refuse_links`, :func:`append_text`): a planted record can neither delete nor grow a
file elsewhere.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from cmn_taichi.errors import CmnError

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]

LOCK = ".cmn_taichi.lock"
NO_FOLLOW = getattr(os, "O_NOFOLLOW", 0)  # opening a symbolic link fails (POSIX)


@contextlib.contextmanager
def hold(folder: str | Path, what: str | None = None, name: str = LOCK) -> Iterator[Path]:
    """Hold ``folder`` (made where missing) for the block: no other process holds it until
    the block ends. A folder this call made and the block left empty is removed again, so that
    a run refused at its start leaves nothing behind.

    Args:
        what: what a refusal names (default ``--out FOLDER``).
        name: the lock file's name: one file of the folder is held with a name of its own.

    Raises:
        CmnError: another process holds it (its PID is named).
    """
    folder = Path(folder)
    made = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    handle = _acquire(path, what or f"--out {folder}")
    try:
        yield folder
    finally:
        # removed while still held: closed first, another run could lock it and lose it
        with contextlib.suppress(OSError):  # Windows removes no open file: it stays, unlocked
            path.unlink(missing_ok=True)
        os.close(handle)
        if made:
            with contextlib.suppress(OSError):  # kept where the run wrote into it
                folder.rmdir()


def _acquire(path: Path, what: str) -> int:
    """A descriptor of ``path`` under this process's exclusive lock, with our PID in it."""
    while True:
        handle = os.open(path, os.O_RDWR | os.O_CREAT | NO_FOLLOW, 0o644)
        try:
            if fcntl is not None:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(handle)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise
            holder = _holder(path)
            raise CmnError(
                f"{what} is in use by {holder} (another run writing there); wait for it to end, "
                "or choose another"
            ) from None
        # the holder before us may have removed the file between our open and our lock: then
        # the lock is on a file no one else sees, and we take the one at the path again
        try:
            current = os.stat(path, follow_symlinks=False).st_ino
        except FileNotFoundError:
            current = None
        if current == os.fstat(handle).st_ino:
            os.ftruncate(handle, 0)
            os.write(handle, f"{os.getpid()}\n".encode())
            return handle
        os.close(handle)


def _holder(path: Path) -> str:
    try:
        pid = int(path.read_text().strip())
    except (OSError, ValueError):
        return "another process"
    return f"process {pid}"


def inside(folder: Path, name: object, what: str) -> Path:
    """``folder / name`` for a ``name`` read from one of the folder's records, checked to be a
    plain file name in the folder itself (no path separators, no ``..``, nothing hidden).

    Raises:
        CmnError: ``name`` is not such a name (``what`` names the record holding it).
    """
    if (
        not isinstance(name, str)
        or not name
        or name != Path(name).name
        or name.startswith(".")
        or "\\" in name
        or "\x00" in name
    ):
        raise CmnError(f"{what} names {name!r}, which is not a file of {folder}; it is damaged")
    return folder / name


def refuse_links(folder: Path, names: Iterable[str]) -> None:
    """Refuse a folder where any of the run's own files ``names`` is a symbolic link: a run's
    records are written in place, never through a link to somewhere else.

    Raises:
        CmnError: one of them is a link (named, with where it points).
    """
    for name in names:
        path = folder / name
        if path.is_symlink():
            raise CmnError(
                f"{path} is a symbolic link (to {os.readlink(path)}); a run writes its records "
                "only into its own folder: remove the link, or choose another --out"
            )


def append_text(path: Path, text: str) -> None:
    """Append ``text`` to ``path`` (made where missing), never through a symbolic link, and
    flush it to the file before returning."""
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | NO_FOLLOW
    try:
        handle = os.open(path, flags, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise CmnError(f"{path} is a symbolic link; a run never writes through one") from None
        raise
    try:
        with os.fdopen(handle, "a") as stream:
            stream.write(text)
            stream.flush()
    except OSError as exc:  # a full disk: say which file
        if exc.errno is not None and exc.filename is None:
            exc.filename = str(path)
        raise


def holds_files(folder: Path) -> bool:
    """Whether ``folder`` holds anything besides a run's lock."""
    return folder.is_dir() and any(p.name != LOCK for p in folder.iterdir())


def checkpoint_lock(path: Path) -> str:
    """The name of the lock file that holds the single output file ``path`` in its folder."""
    return f".{path.name}.lock"


def check_writable(path: Path, force: bool, suffixes: tuple[str, ...] = ()) -> Path:
    """An output file that can be written: of one of ``suffixes`` (if given), in a folder that
    is or can be made, not a folder itself, and not overwritten unless ``--force`` was given."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise CmnError(f"--out {path} must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise CmnError(f"--out {path} is a folder; give a file name")
    if path.exists() and not force:
        raise CmnError(f"{path} exists; pass --force to overwrite it")
    _check_folder_can_hold(path.parent)
    return path


def check_output_folder(path: Path) -> Path:
    """An output folder that is, or can be made, and written into."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CmnError(f"--out {path} is a file, not a folder")
    _check_folder_can_hold(path)
    return path


RUN_RECORDS = {
    "run.json": "an evaluation",
    "manifest.json": "a dataset",
    "reproduction.json": "a reproduction",
    "buildings.json": "a buildings table",
}
"""The file that marks a folder as another command's run, and what run it is."""


def refuse_run_folder(path: Path) -> None:
    """Refuse to write loose files (maps, houses, navigate's episodes) into a folder that holds
    an evaluation, a dataset or a reproduction: they would mix with its records, where
    ``evaluate``, ``dataset`` and ``reproduce`` themselves refuse a folder of another run.

    Raises:
        CmnError: ``path`` holds another command's run.
    """
    for name, what in RUN_RECORDS.items():
        if (Path(path) / name).is_file():
            raise CmnError(f"--out {path} holds {what} ({name}); choose another --out")


def _check_folder_can_hold(folder: Path) -> None:
    """``folder`` exists and is writable, or its nearest existing ancestor is a writable folder
    (so that it can be made)."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise CmnError(f"cannot write under {folder}: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise CmnError(f"cannot write under {folder}: {existing} is not writable")
