"""Output paths checked before the work that fills them.

A command that trains or simulates for minutes checks where its results go first: a path
that is a file where a folder is wanted (or the reverse), or a folder it cannot write to, is
named at once instead of after the run.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from intent.errors import IntentError


class OutputPathError(IntentError):
    """An output path cannot take what a command will write."""


def writable_folder(path: str | Path) -> Path:
    """``path`` as an output folder: created if missing, refused if a file or not writable."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise OutputPathError(f"cannot write into {folder}: {error.strerror or error}") from None
    return folder


def writable_file(path: str | Path) -> Path:
    """``path`` as an output file: refused if a folder, or if its folder cannot be written."""
    file = Path(path)
    if file.is_dir():
        raise OutputPathError(f"{file} is a folder; give a file name")
    writable_folder(file.parent)
    return file
