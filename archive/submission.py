"""A study submitted to the archive: its spec planned into runs, its model files stored by hash.

Submission is idempotent by owner and spec content (the archive keeps one study per owner and spec):
a repeat returns the existing study with its recorded seed, so a restarted runner resumes it. Another
owner's submission of the same spec is a study of its own planned with the first study's seed, so its
runs are the same runs (shared: computed once, whoever asked first). Models are
stored in the archive once, by content hash, and the runs name them by hash (``archive:<hash>``),
so any worker on any machine reads the same model. The CLI, the API and the viewer submit here.
"""

from __future__ import annotations

from pathlib import Path

from archive.identity import document_hash
from archive.records import RunKey, StudyRecord
from archive.references import MODEL_FIELDS, is_model_ref, model_ref
from archive.store import Archive, NotFoundError
from solver.fe.io import model_format
from solver.study.spec import StudyPlan, StudySpec, plan


class StudyInputError(ValueError):
    """A study that cannot be submitted as given (names the field and the reason)."""


def submit(
    archive: Archive,
    spec: StudySpec,
    spec_document: str,
    *,
    base_dir: Path,
    owner: str | None = None,
    spec_format: str = "yaml",
    visibility: str = "shared",
) -> tuple[StudyRecord, StudyPlan]:
    """The owner's study of this spec in the archive (created, or the existing one) and its plan. The
    spec document is YAML (what the CLI reads) or JSON (what the API receives); its identity is its
    owner and its content either way, so the same spec in either format is the same study."""
    digest = document_hash(spec_document, spec_format)
    existing = archive.owned_study(digest, owner)
    the_plan = plan(spec, entropy=_recorded_entropy(archive, existing, digest))
    if existing is not None:
        return existing, the_plan
    stored: dict[str, str] = {}
    docs = [_archived_document(archive, c.document, base_dir, stored) for c in the_plan.cases]
    runs = [
        RunKey(
            case_index=ch.case,
            realization=ch.first_realization,
            inputs={"ride": docs[ch.case], "chunk": _chunk_doc(ch)},
            seed_entropy=the_plan.entropy,
            spawn_key=(ch.spawn_offset + ch.first_realization,),
        )
        for ch in the_plan.chunks
    ]
    study = archive.create_study(
        spec_document,
        [c.parameters for c in the_plan.cases],
        runs,
        spec_format=spec_format,
        title=spec.name,
        owner=owner,
        visibility=visibility,
    )
    return study, the_plan


def _store_model(archive: Archive, path: Path, field_name: str) -> str:
    if not path.is_file():
        raise StudyInputError(f"{field_name}: no such file: {path}")
    fmt = model_format(path) or "bdf"
    record = archive.put_model(path.read_bytes().decode(errors="replace"), fmt, title=path.name)
    return model_ref(record.content_hash)


def _archived_document(archive: Archive, doc: dict, base_dir: Path, stored: dict[str, str]) -> dict:
    """The case's ride document with its model files replaced by archive references."""
    doc = dict(doc)
    for name in MODEL_FIELDS:
        value = doc.get(name)
        if isinstance(value, str) and not is_model_ref(value):
            path = Path(value) if Path(value).is_absolute() else base_dir / value
            key = str(path.resolve())
            if key not in stored:
                stored[key] = _store_model(archive, path, f"base.{name}")
            doc[name] = stored[key]
    return doc


def _chunk_doc(ch) -> dict:
    return {
        "case": ch.case,
        "first_realization": ch.first_realization,
        "count": ch.count,
        "spawn_offset": ch.spawn_offset,
    }


def _recorded_entropy(archive: Archive, study: StudyRecord | None, digest: str) -> int | None:
    """The seed entropy recorded for this spec: the owner's own study's, else that of any owner's
    study of the same content (so the runs come out identical, and are shared); None for a new spec."""
    if study is None:
        try:
            study = archive.get_study(digest)
        except NotFoundError:
            return None
    runs = archive.study_runs(study.id)
    return next((r.run.seed_entropy for r in runs if r.run.seed_entropy is not None), None)
