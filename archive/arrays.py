"""Immutable, content-addressed array files: a run's histories, mode shapes, load cases, displacements.

**Why HDF5 (h5py) rather than Zarr.** What is stored is a few to a few dozen named arrays per run, each a
few kB to a few MB, written once and read many times, often in part (one history, every tenth sample, for
a plot). HDF5 puts the whole set in *one* file, so publishing it is a single atomic ``os.replace`` and an
artifact is one path, one size, one checksum; a Zarr v3 store is a directory of many small chunk files
(sharding aside), whose publication is not one atomic step and whose file count grows with every run.
HDF5's known weakness, a single writer per file, does not bite here: each writer process fills its own
temporary file and nothing is ever written after publication, so concurrent workers never share a file
being written, and readers only ever open complete, immutable files. Partial reads are native: h5py
reads a slice or a strided hyperslab of one dataset without reading the rest of the file. Zarr's
strengths (object stores, parallel chunk writes into one array) are not needed by per-run files.

**Identity.** The hash is SHA-256 over the canonical content — for each array, in name order: the name,
the dtype in little-endian form, the shape and the C-order little-endian bytes — not over the file's
bytes (HDF5 files carry library-version details). Identical content therefore maps to the same file
whatever the dict order, byte order or memory layout of the arrays, and writing it again is a no-op.

**Atomic publication.** Write ``<dir>/.tmp-<random>.h5`` in the destination directory, fsync it,
``os.replace`` it onto ``<root>/<hash[:2]>/<hash>.h5``, fsync the directory. A crash leaves at worst an
orphaned temporary file (never at a final name; :meth:`ArrayStore.remove_temporaries` clears old ones);
two writers racing on the same content both replace the file with identical content.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from archive.files import TEMP_PREFIX, fsync_file, publish, remove_older, temporary_file

MEDIA_TYPE = "application/x-hdf5"
_SUFFIX = ".h5"
_HASH_ATTR = "sledyne_content_hash"
_HASH_PATTERN = re.compile(r"[0-9a-f]{64}")
# The canonical-content format version: changing the hashed layout changes every identity.
_HASH_DOMAIN = b"sledyne-arrays-v1\0"
# Test hook: a process with SLEDYNE_ARCHIVE_PAUSE_AT=<point> stops there (after touching the file named
# by SLEDYNE_ARCHIVE_PAUSE_MARKER) so that a test can SIGKILL it at a known place. Costs one getenv.
PAUSE_ENV = "SLEDYNE_ARCHIVE_PAUSE_AT"
PAUSE_MARKER_ENV = "SLEDYNE_ARCHIVE_PAUSE_MARKER"


class ArrayIntegrityError(RuntimeError):
    """A stored file's content does not hash to its name."""


@dataclass(frozen=True)
class ArrayInfo:
    dtype: np.dtype
    shape: tuple[int, ...]


@dataclass(frozen=True)
class StoredArrays:
    content_hash: str
    path: str  # relative to the store root
    size: int  # bytes on disk


def canonical_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays in canonical form: name order, C-contiguous, little-endian, numeric or boolean."""
    out = {}
    for name in sorted(arrays):
        _check_name(name)
        a = np.asarray(arrays[name])
        if a.dtype.kind not in "biufc":
            raise TypeError(f"array {name!r}: dtype {a.dtype} is not numeric or boolean")
        # order="C" rather than ascontiguousarray, which would turn a 0-d array into shape (1,).
        out[name] = np.asarray(a, dtype=a.dtype.newbyteorder("<"), order="C")
    return out


def arrays_hash(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of the canonical content (names, dtypes, shapes, bytes) of a set of named arrays."""
    return _hash_canonical(canonical_arrays(arrays))


def _hash_canonical(canonical: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256(_HASH_DOMAIN)
    for name, a in canonical.items():
        header = json.dumps([name, a.dtype.str, list(a.shape)], separators=(",", ":")).encode()
        h.update(len(header).to_bytes(8, "little"))
        h.update(header)
        h.update(a.nbytes.to_bytes(8, "little"))
        h.update(a.reshape(-1).view(np.uint8))
    return h.hexdigest()


def pause_point(point: str) -> None:
    """Stop here for a crash test when SLEDYNE_ARCHIVE_PAUSE_AT names this point (see PAUSE_ENV)."""
    if os.environ.get(PAUSE_ENV) != point:
        return
    marker = os.environ.get(PAUSE_MARKER_ENV)
    if marker:
        Path(marker).write_text(point)
    while True:  # until the test kills the process
        time.sleep(60)


class ArrayStore:
    """Content-addressed HDF5 files under one root directory, shared by every process of the archive."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    def relative_path(self, content_hash: str) -> str:
        if not _HASH_PATTERN.fullmatch(content_hash):
            raise ValueError(f"not a content hash: {content_hash!r}")
        return f"{content_hash[:2]}/{content_hash}{_SUFFIX}"

    def path(self, content_hash: str) -> Path:
        return self.root / self.relative_path(content_hash)

    def exists(self, content_hash: str) -> bool:
        return self.path(content_hash).is_file()

    def put(self, arrays: Mapping[str, np.ndarray]) -> StoredArrays:
        """Store a set of named arrays (idempotent: the same content is one file, written once)."""
        canonical = canonical_arrays(arrays)
        digest = _hash_canonical(canonical)
        final = self.path(digest)
        if not final.is_file():
            with temporary_file(final.parent, _SUFFIX) as temp:
                self._write(temp, canonical, digest)
                pause_point("arrays-temp-written")
                publish(temp, final)
        return StoredArrays(digest, self.relative_path(digest), final.stat().st_size)

    def _write(self, temp: Path, canonical: Mapping[str, np.ndarray], digest: str) -> None:
        # locking=False: the temporary file is this process's alone, and HDF5's file locks fail on some
        # network file systems that a shared array directory may sit on.
        with h5py.File(temp, "w", locking=False, track_order=True) as f:
            f.attrs[_HASH_ATTR] = digest
            for name, a in canonical.items():
                # Contiguous, uncompressed: strided and sliced reads touch only the bytes they need,
                # and float histories barely compress.
                f.create_dataset(name, data=a, track_times=False)
        fsync_file(temp)

    @contextlib.contextmanager
    def _open(self, content_hash: str) -> Iterator[h5py.File]:
        path = self.path(content_hash)
        if not path.is_file():
            raise KeyError(f"no arrays with content hash {content_hash}")
        # Published files are immutable, so readers need no locks.
        with h5py.File(path, "r", locking=False) as f:
            yield f

    def names(self, content_hash: str) -> dict[str, ArrayInfo]:
        """The arrays in a file with their dtypes and shapes, reading no data."""
        with self._open(content_hash) as f:
            return {name: ArrayInfo(f[name].dtype, tuple(f[name].shape)) for name in sorted(f)}

    def get(self, content_hash: str, *, verify: bool = False) -> dict[str, np.ndarray]:
        """Every array of a file; ``verify`` re-hashes the content against the name."""
        with self._open(content_hash) as f:
            out = {name: f[name][()] for name in sorted(f)}
        out = {name: np.asarray(a) for name, a in out.items()}
        if verify:
            found = _hash_canonical(canonical_arrays(out))
            if found != content_hash:
                raise ArrayIntegrityError(f"{self.path(content_hash)} holds content {found}, not {content_hash}")
        return out

    def read(self, content_hash: str, name: str, selection: slice | tuple | int | None = None) -> np.ndarray:
        """One array, or a part of it (``np.s_[::10]``, ``np.s_[:, 1000:2000]``), reading only that part."""
        with self._open(content_hash) as f:
            if name not in f:
                raise KeyError(f"no array {name!r} in {content_hash}; it has {sorted(f)}")
            return np.asarray(f[name][() if selection is None else selection])

    def remove_temporaries(self, older_than_s: float = 3600.0) -> int:
        """Delete temporary files left by writers that crashed; returns how many were removed."""
        return remove_older(self.root.glob(f"*/{TEMP_PREFIX}*{_SUFFIX}"), older_than_s)


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not name or "/" in name or name in (".", "..") or name.startswith(" "):
        raise ValueError(f"array names are non-empty strings without '/': {name!r}")
