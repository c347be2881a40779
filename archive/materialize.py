"""Archived models as local files: what a solver that reads files needs of an ``archive:<hash>`` name.

The readers go by file name (``solver.fe.io``), so a model document is written once per content
hash under ``<data dir>/models`` with its format's suffix (atomically: workers on one machine share
the cache), and a ride document's model names are swapped for those paths (``ride_document``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from archive.references import MODEL_FIELDS, is_model_ref, referenced_hash
from archive.store import Archive
from solver.fe.io import FORMAT_SUFFIX

# (data directory, content hash) -> the file written for it. A content hash names the same bytes for
# ever, so once its file exists its row (the whole document) need not be read again: every chunk a
# worker rides and every case a submission checks asked for it.
_MATERIALIZED: dict[tuple[str, str], Path] = {}


def materialize_model(archive: Archive, content_hash: str) -> Path:
    """The model document as a local file (written once per content hash, atomically)."""
    key = (str(archive.settings.data_dir), content_hash)
    known = _MATERIALIZED.get(key)
    if known is not None and known.is_file():
        return known
    record = archive.get_model(content_hash)
    cache = Path(archive.settings.data_dir) / "models"
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{content_hash}{FORMAT_SUFFIX.get(record.format, '.bdf')}"
    if not path.exists():
        # A name of its own per writer: worker threads of one process materialize at the same time.
        fd, temp = tempfile.mkstemp(dir=cache, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(record.document)
        os.replace(temp, path)
    _MATERIALIZED[key] = path
    return path


def ride_document(archive: Archive, ride: dict) -> dict:
    """A ride spec document with its archived models (``model``, ``modal_model``) as local files."""
    doc = dict(ride)
    for name in MODEL_FIELDS:
        value = doc.get(name)
        if is_model_ref(value):
            doc[name] = str(materialize_model(archive, referenced_hash(value)))
    return doc
