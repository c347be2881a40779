"""Artifacts: the files that belong to a model, a study or a run, and a study's Parquet tables.

Arrays go to the content-addressed HDF5 store (``archive.arrays``), tables to Parquet files named by
their hash; each file is published atomically before the row that points at it, and the same
content, kind and owner is one file and one row. ``Artifacts`` is a part of
:class:`archive.store.Archive` (its sessions, clock and stores).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TypeVar

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy import select

from archive.arrays import MEDIA_TYPE as HDF5_MEDIA_TYPE
from archive.errors import NotFoundError
from archive.files import TEMP_PREFIX, file_sha256, fsync_file, publish, remove_older, temporary_file
from archive.records import ArtifactRecord, Page
from archive.rows import artifact_record
from archive.summary_table import TableRow, build_study_table
from archive.tables import Artifact, Case, Run, Study, StudyRunLink

T = TypeVar("T")

PARQUET_MEDIA_TYPE = "application/vnd.apache.parquet"
STUDY_TABLE = "study-table"  # artifact kind of a study's Parquet summary table


class Artifacts:
    """The artifact methods of :class:`archive.store.Archive`."""

    def attach_arrays(
        self,
        arrays: Mapping[str, np.ndarray],
        kind: str,
        *,
        run_id: int | None = None,
        model_id: int | None = None,
        study_id: int | None = None,
    ) -> ArtifactRecord:
        """Store arrays that belong to a model (mode shapes), a study or a run, beyond a run's own
        result (idempotent: the same content, kind and owner is one file and one row)."""
        if sum(x is not None for x in (run_id, model_id, study_id)) != 1:
            raise ValueError("an artifact belongs to exactly one of run_id, model_id, study_id")
        stored = self.arrays.put(arrays)
        return self._register_artifact(
            stored.content_hash, kind, stored.path, stored.size, HDF5_MEDIA_TYPE, run_id, model_id, study_id
        )

    def _register_artifact(self, digest, kind, path, size, media_type, run_id, model_id, study_id) -> ArtifactRecord:
        """The artifact row of this content, kind and owner (created on first registration)."""
        key = {"content_hash": digest, "kind": kind, "run_id": run_id, "model_id": model_id, "study_id": study_id}
        same = [getattr(Artifact, k).is_(None) if v is None else getattr(Artifact, k) == v for k, v in key.items()]
        with self._write() as s:
            row = s.scalars(select(Artifact).where(*same)).first()
            if row is None:
                row = Artifact(**key, path=path, size=size, media_type=media_type, created_at=self.clock())
                s.add(row)
                s.flush()
            return artifact_record(row)

    def remove_temporaries(self, older_than_s: float = 3600.0) -> int:
        """Delete temporary files that crashed writers left in the array and table directories."""
        removed = self.arrays.remove_temporaries(older_than_s)
        return removed + remove_older(self.table_dir.glob(f"{TEMP_PREFIX}*"), older_than_s)

    def artifact_path(self, artifact: ArtifactRecord) -> Path:
        """Where an artifact's file is on this machine (paths are stored relative to their store)."""
        root = self.table_dir if artifact.media_type == PARQUET_MEDIA_TYPE else self.arrays.root
        return root / artifact.path

    def list_artifacts(
        self,
        *,
        run_id: int | None = None,
        model_id: int | None = None,
        study_id: int | None = None,
        kind: str | None = None,
        cursor: str | None = None,
        limit: int = 100,
    ) -> Page[ArtifactRecord]:
        stmt = select(Artifact)
        filters = {"run_id": run_id, "model_id": model_id, "study_id": study_id, "kind": kind}
        for column, value in (
            (Artifact.run_id, run_id),
            (Artifact.model_id, model_id),
            (Artifact.study_id, study_id),
            (Artifact.kind, kind),
        ):
            if value is not None:
                stmt = stmt.where(column == value)
        return self._page(stmt, Artifact.id, artifact_record, "artifacts", filters, cursor, limit)

    # --- study tables --------------------------------------------------------------------------------

    def study_table(self, study_id: int) -> pa.Table:
        """The study's runs as an Arrow table, one row per (case, realization) (see summary_table)."""
        stmt = (
            select(
                StudyRunLink.study_id,
                Case.index,
                StudyRunLink.realization,
                Run.id,
                Run.content_hash,
                Run.status,
                Run.attempt,
                Run.worker,
                Run.seed_entropy,
                Run.spawn_key,
                Run.arrays_hash,
                Run.started_at,
                Run.finished_at,
                Run.error,
                Case.parameters,
                Run.summary,
            )
            .join(Case, Case.id == StudyRunLink.case_id)
            .join(Run, Run.id == StudyRunLink.run_id)
            .where(StudyRunLink.study_id == study_id)
            .order_by(Case.index, StudyRunLink.realization)
        )
        with self._read() as s:
            if s.get(Study, study_id) is None:
                raise NotFoundError(f"no study {study_id}")
            rows = [TableRow(*row) for row in s.execute(stmt)]
        return build_study_table(rows)

    def write_parquet(self, study_id: int, table: pa.Table | None = None, *, kind: str = STUDY_TABLE) -> Path:
        """Write a study table as Parquet, content-addressed (``<table dir>/<hash[:2]>/<hash>.parquet``,
        temp file + fsync + rename) and registered as the study's artifact of ``kind``; returns its
        path. The table defaults to the run summaries (``study_table``); a caller with a richer
        per-realization table passes it. New content is a new file, unchanged content the same one."""
        table = self.study_table(study_id) if table is None else table
        final, _ = self.write_parquet_with(
            study_id, lambda temp: pq.write_table(table, temp, compression="zstd"), kind=kind
        )
        return final

    def write_parquet_with(self, study_id: int, write: Callable[[Path], T], *, kind: str) -> tuple[Path, T]:
        """``write_parquet`` for a file too large to hold as one table: ``write(temp)`` writes the
        Parquet file (a ParquetWriter, a row group at a time), which is then published and registered
        as ``write_parquet``'s is. Returns the file and what ``write`` returned."""
        with temporary_file(self.table_dir, ".parquet") as temp:
            made = write(temp)
            fsync_file(temp)
            digest = file_sha256(temp)
            relative = f"{digest[:2]}/{digest}.parquet"
            final = self.table_dir / relative
            publish(temp, final)
        self._register_artifact(digest, kind, relative, final.stat().st_size, PARQUET_MEDIA_TYPE, None, None, study_id)
        return final, made
