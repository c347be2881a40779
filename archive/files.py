"""Publishing a file atomically: the one way the archive puts a file where others can see it.

Write to a temporary name in the destination directory (same file system, so the rename is atomic),
fsync the file, ``os.replace`` it onto its final name, fsync the directory (the new entry lives there).
A reader sees the old state or the complete new file, never a part; a crash leaves at worst a temporary
file, which no final name points to (``remove_older`` clears those).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

TEMP_PREFIX = ".tmp-"


@contextlib.contextmanager
def temporary_file(directory: Path, suffix: str) -> Iterator[Path]:
    """A fresh temporary path in ``directory``; whatever is left at it afterwards is removed."""
    directory.mkdir(parents=True, exist_ok=True)
    temp = directory / f"{TEMP_PREFIX}{secrets.token_hex(8)}{suffix}"
    try:
        yield temp
    finally:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()


def fsync_file(path: Path) -> None:
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())


def publish(temp: Path, final: Path) -> None:
    """Move a complete, fsynced temporary file onto its final name, durably."""
    final.parent.mkdir(parents=True, exist_ok=True)
    os.replace(temp, final)
    fd = os.open(final.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove_older(paths: Iterable[Path], older_than_s: float) -> int:
    """Delete the files among ``paths`` last modified over ``older_than_s`` ago (crashed writers'
    temporaries); returns how many were removed."""
    cutoff = time.time() - older_than_s
    removed = 0
    for temp in paths:
        with contextlib.suppress(FileNotFoundError):
            if temp.stat().st_mtime < cutoff:
                temp.unlink()
                removed += 1
    return removed


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, read a MiB at a time (a study's table can be hundreds of MB)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            h.update(block)
    return h.hexdigest()
