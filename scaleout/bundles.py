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
except ImportError:  # not on Windows: copies a killed worker left stay in its temporary folder
    fcntl = None  # type: ignore[assignment]

#: Folders a worker process has materialised, by digest: each bundle is written once per process.
_MATERIALISED: dict[str, Path] = {}
#: A materialised copy's folder name in the temporary folder: this, the writer's process id, "_".
_COPY_PREFIX = "glovebox_bundle_"
#: A copy's folder with no owner this much older than its last change is removed [s]; the age
#: covers the instant between a folder's creation and its owner's lock on it.
_ORPHAN_AGE_S = 60.0
#: The open folders whose locks say that this process still uses its copies (held until it exits).
_OWNED: list[int] = []


def _own(folder: Path) -> None:
    """Lock ``folder`` for this process's lifetime: the kernel drops the lock however it ends."""
    if fcntl is None:
        return
    descriptor = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(descriptor, fcntl.LOCK_EX)
    _OWNED.append(descriptor)


def _remove_orphaned_copies() -> None:
    """Remove the copies in this machine's temporary folder whose process ended without removing them.

    A copy is an orphan when no process holds its folder's lock: the kernel drops a process's
    locks when it ends, however it ends, and a lock holds across containers that share the folder
    on one machine, where process ids do not. Other users' copies cannot be opened, and stay.
    """
    if fcntl is None:
        return
    now = time.time()
    for folder in Path(tempfile.gettempdir()).glob(f"{_COPY_PREFIX}*_*"):
        if re.fullmatch(rf"{_COPY_PREFIX}[0-9]+_.*", folder.name) is None:
            continue  # not a copy this module wrote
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

        A worker killed outside Python's exit (SIGKILL, a terminated pool) cannot remove its
        copies: each process holds a lock on its copies' folders, and removes the unlocked ones
        that others left before it writes its first.
        """
        key = self.digest
        # A copy that went (a clean-up of the temporary folder in a long-lived worker) is written again.
        if key not in _MATERIALISED or not _MATERIALISED[key].exists():
            if not _MATERIALISED:
                _remove_orphaned_copies()
            folder = Path(tempfile.mkdtemp(prefix=f"{_COPY_PREFIX}{os.getpid()}_"))
            _own(folder)
            atexit.register(shutil.rmtree, folder, ignore_errors=True)
            _MATERIALISED[key] = self.write_to(folder)
        return _MATERIALISED[key]

    def install(self, target: Path) -> None:
        """Write a folder bundle as ``target`` atomically: complete, or not there at all.

        An existing ``target`` is replaced only once the new one is complete. Staging folders
        that an install of the same target killed mid-way left beside it are removed first.
        """
        if not self.is_folder:
            raise ValueError("install() takes a folder bundle")
        target.parent.mkdir(parents=True, exist_ok=True)
        # What an install of this target killed mid-way left (the driver is the folder's one writer).
        for stale in target.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
            shutil.rmtree(stale, ignore_errors=True)
        # mkdir, not mkdtemp: the installed folder gets the umask's permissions, as any other folder.
        staging = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
        staging.mkdir()
        try:
            self.write_to(staging)
            if target.exists():
                old = target.with_name(f".{target.name}.old")
                shutil.rmtree(old, ignore_errors=True)
                os.replace(target, old)
                os.replace(staging, target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
