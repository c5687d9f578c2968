"""Files carried to workers, or back from them, by value: no shared filesystem needed."""

from __future__ import annotations

import atexit
import glob
import hashlib
import os
import re
import shutil
import tempfile
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

try:
    import fcntl
except ImportError:  # not on Windows: the copies a killed worker left stay in the temporary folder
    fcntl = None  # type: ignore[assignment]

#: The copies this process has materialised, by digest: each bundle is written once per process.
_MATERIALISED: dict[str, Path] = {}
#: A process's folder of copies in the temporary folder is named this, its process id, "_", a suffix.
_COPY_PREFIX = "glovebox_bundle_"
#: A folder of copies whose process holds no lock on it this much after its last change is
#: removed [s]; the age covers the instant between a folder's creation and its lock.
_ORPHAN_AGE_S = 60.0
#: This process's folder of copies and the open descriptor whose lock on it says the process runs.
_PROCESS_FOLDER: Path | None = None
_PROCESS_LOCK: int | None = None


def _process_folder() -> Path:
    """The folder of this process's copies, made and locked at its first copy (or again, if it went)."""
    global _PROCESS_FOLDER, _PROCESS_LOCK
    if _PROCESS_FOLDER is not None and _PROCESS_FOLDER.is_dir():
        return _PROCESS_FOLDER
    if _PROCESS_FOLDER is None:
        _remove_orphaned_copies()
    if _PROCESS_LOCK is not None:
        os.close(_PROCESS_LOCK)
        _PROCESS_LOCK = None
    folder = Path(tempfile.mkdtemp(prefix=f"{_COPY_PREFIX}{os.getpid()}_"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    _PROCESS_FOLDER = folder
    _PROCESS_LOCK = _lock(folder)
    return folder


def _lock(folder: Path) -> int | None:
    """An open descriptor that holds ``folder``'s lock for this process's lifetime.

    The kernel drops the lock however the process ends. None where the file system takes no
    locks: the clean-ups cannot take one there either, so they leave every folder.
    """
    if fcntl is None:
        return None
    descriptor = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
    except OSError:
        os.close(descriptor)
        return None
    return descriptor


def _remove_orphaned_copies() -> None:
    """Remove the folders of copies, in this machine's temporary folder, that no running process holds.

    A folder is an orphan when no process holds its lock: the kernel drops a process's
    locks when it ends, however it ends, and a lock holds across containers that share the folder
    on one machine, where process ids do not. Other users' folders cannot be opened, and stay.
    """
    if fcntl is None:
        return
    now = time.time()
    for folder in Path(tempfile.gettempdir()).glob(f"{_COPY_PREFIX}*_*"):
        if re.fullmatch(rf"{_COPY_PREFIX}[0-9]+_.*", folder.name) is None:
            continue  # not a folder this module wrote
        try:
            if now - folder.lstat().st_mtime < _ORPHAN_AGE_S or not folder.is_dir() or folder.is_symlink():
                continue
            descriptor = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            continue  # gone meanwhile, or another user's
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(descriptor)
            continue  # its process runs
        try:
            shutil.rmtree(folder, ignore_errors=True)
        finally:
            os.close(descriptor)


@dataclass(frozen=True)
class FileBundle:
    """A file or a folder's files as bytes: ``files`` maps a relative POSIX path to its contents.

    ``is_folder`` tells which it was; a file bundle holds one entry, the file's name.
    """

    files: tuple[tuple[str, bytes], ...]
    is_folder: bool

    @classmethod
    def of(cls, path: Path | str, *, only: Sequence[str] | None = None) -> FileBundle:
        """Read ``path`` (a file, or a folder with everything under it) into memory.

        ``only``: for a folder, just these relative paths (those that exist).
        """
        source = Path(path)
        if source.is_file():
            return cls(((source.name, source.read_bytes()),), is_folder=False)
        if source.is_dir():
            items = sorted(source.rglob("*")) if only is None else sorted(source / name for name in only)
            files = tuple((item.relative_to(source).as_posix(), item.read_bytes()) for item in items if item.is_file())
            return cls(files, is_folder=True)
        raise FileNotFoundError(f"{source}: no such file or folder to send to the workers")

    @property
    def digest(self) -> str:
        """SHA-256 hex digest of the names and contents."""
        hasher = hashlib.sha256(b"folder" if self.is_folder else b"file")
        for name, data in self.files:
            hasher.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
        return hasher.hexdigest()

    def write_to(self, folder: Path) -> Path:
        """Write the files under ``folder``; returns the file's path, or ``folder`` for a folder bundle."""
        for name, data in self.files:
            target = folder / name
            if not target.resolve().is_relative_to(folder.resolve()):
                raise ValueError(f"bundle entry {name!r} lies outside {folder}")
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        return folder if self.is_folder else folder / self.files[0][0]

    def materialise(self) -> Path:
        """A copy on this process's local disk (a temporary folder removed when the process exits).

        The copies live in one folder per process, which the process holds a lock on while it
        runs. A worker killed outside Python's exit (SIGKILL, a terminated pool) cannot remove its
        folder: each process removes those that no process holds before it writes its first copy.
        """
        key = self.digest
        copy = _MATERIALISED.get(key)
        # A copy that went (a clean-up of the temporary folder in a long-lived worker) is written again.
        if copy is None or not copy.exists():
            folder = _process_folder() / key[:16]
            folder.mkdir(exist_ok=True)
            copy = _MATERIALISED[key] = self.write_to(folder)
        return copy

    def install(self, target: Path) -> None:
        """Write a folder bundle as ``target`` atomically: complete, or not there at all.

        An existing ``target`` is replaced only once the new one is complete. What an install of
        the same target killed mid-way left beside it goes first: its staging folders, and the
        previous folder it had moved aside (put back as ``target`` when ``target`` is missing, so
        nothing installed before is lost).
        """
        if not self.is_folder:
            raise ValueError("install() takes a folder bundle")
        target.parent.mkdir(parents=True, exist_ok=True)
        # What an install of this target killed mid-way left (the driver is the folder's one writer).
        for stale in target.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
            shutil.rmtree(stale, ignore_errors=True)
        old = target.with_name(f".{target.name}.old")
        if old.is_dir() and not target.exists():
            os.replace(old, target)  # killed between its two renames: the last complete install
        shutil.rmtree(old, ignore_errors=True)
        # mkdir, not mkdtemp: the installed folder gets the umask's permissions, as any other folder.
        staging = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
        staging.mkdir()
        try:
            self.write_to(staging)
            if target.exists():
                os.replace(target, old)
                os.replace(staging, target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
