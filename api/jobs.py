"""A study seen as a job: status, progress, timestamps, error and links, from the archive alone.

The job's status is the study's, except that a study whose runs are all done is still ``running``
until its reduce step has stored the summary tables: a client told ``succeeded`` can fetch every
result at once. Progress counts rides (realizations of cases), the unit the engineer thinks in, and
runs (chunks), the unit of work. A finished study whose reduce message was lost (a Redis restart)
gets it again when its job is looked at.
"""

from __future__ import annotations

import functools
import logging
import re
import threading
import time
from datetime import UTC, datetime

from api.schemas import Job, JobLinks, Progress
from api.settings import API_PREFIX
from archive.identity import parse_document
from archive.queue import publish_reduce
from archive.records import RunStatus, StudyRecord, StudyStatus
from archive.reduce import RESULTS_TABLE, TABLES
from archive.store import Archive, StudyState

log = logging.getLogger(__name__)

_REDUCE_AGAIN_AFTER_S = 10.0  # a finished study still without tables this long gets its reduce step again
_reduce_requested: dict[int, float] = {}
_reduce_lock = threading.Lock()


@functools.lru_cache(maxsize=4096)
def _total_rides(content_hash: str, spec: str, spec_format: str, n_cases: int) -> int:
    realizations = (parse_document(spec, spec_format) or {}).get("realizations", 1)
    return n_cases * int(realizations)


def total_rides(study: StudyRecord) -> int:
    """The study's rides: cases × realizations."""
    return _total_rides(study.content_hash, study.spec, study.spec_format, study.n_cases)


def job_status(study: StudyRecord, reduced: bool) -> str:
    if study.status in (StudyStatus.SUCCEEDED, StudyStatus.FAILED) and not reduced:
        return "running"
    return study.status.value


_KINDS = (TABLES, RESULTS_TABLE)  # the artifacts a job links to once they exist


def job_of(archive: Archive, study: StudyRecord, celery=None) -> Job:
    """The job of a study the caller holds."""
    return _job(archive, archive.study_state(study.id, _KINDS, study=study), celery)


def job_by_id(archive: Archive, study_id: int, celery=None, *, visible=lambda study: study) -> Job:
    """The job of study ``study_id``, study and progress read together (a status poll).
    ``visible(study)`` is asked of the study read, before anything is made of it: it raises for a
    study the caller may not see (the poll's visibility check, without a second read of the study)."""
    state = archive.study_state(study_id, _KINDS)
    visible(state.study)
    return _job(archive, state, celery)


def _job(archive: Archive, state: StudyState, celery) -> Job:
    study, counts, done, kinds = state.study, state.counts, state.done, state.kinds
    reduced = TABLES in kinds
    status = job_status(study, reduced)
    total = total_rides(study)
    end = study.finished_at if status in ("succeeded", "failed", "canceled") else datetime.now(UTC)
    elapsed = (end - study.started_at).total_seconds() if study.started_at and end else 0.0
    if celery is not None and study.status in (StudyStatus.SUCCEEDED, StudyStatus.FAILED) and not reduced:
        _reduce_if_lost(celery, study)
    base = f"{API_PREFIX}/studies/{study.id}"
    links = JobLinks(
        self=f"{API_PREFIX}/jobs/{study.id}",
        study=base,
        runs=f"{base}/runs",
        cancel=f"{API_PREFIX}/jobs/{study.id}/cancel" if status in ("queued", "running") else None,
        tables=f"{base}/tables" if reduced else None,
        statistics=f"{base}/tables?format=json" if reduced else None,
        realizations=f"{base}/realizations" if RESULTS_TABLE in kinds else None,
        cases=f"{base}/cases",
    )
    return Job(
        id=study.id,
        status=status,
        stage="reduce" if status == "running" and study.status != StudyStatus.RUNNING else None,
        name=study.title,
        owner=study.owner,
        progress=Progress(
            done=done,
            total=total,
            unit="rides",
            rate_per_s=(done / elapsed) if elapsed > 0 else None,
            runs={k: counts[k] for k in ("queued", "running", "succeeded", "failed", "canceled")},
        ),
        created_at=study.created_at,
        started_at=study.started_at,
        finished_at=study.finished_at if status in ("succeeded", "failed", "canceled") else None,
        error=_error(archive, study) if status == "failed" else None,
        links=links,
    )


def _reduce_if_lost(celery, study: StudyRecord) -> None:
    if study.finished_at is None or (datetime.now(UTC) - study.finished_at).total_seconds() < _REDUCE_AGAIN_AFTER_S:
        return
    now = time.monotonic()
    with _reduce_lock:
        if now - _reduce_requested.get(study.id, -1e9) < _REDUCE_AGAIN_AFTER_S:
            return
        _reduce_requested[study.id] = now
    publish_reduce(celery, study)


def _error(archive: Archive, study: StudyRecord) -> dict:
    """The failure as a problem document: how many runs failed, and the first few reasons; a study
    whose runs all succeeded but whose every ride diverged says so (``archive.reduce``)."""
    failed = archive.study_runs(study.id, status=RunStatus.FAILED)
    diverged = (study.error or {}).get("diverged_realizations") if isinstance(study.error, dict) else None
    if not failed and diverged is not None:
        return {
            "type": "urn:sledyne:problem:rides-diverged",
            "title": "Every ride of the study diverged",
            "detail": f"{diverged} of {study.error.get('realizations')} realizations diverged (see each run's "
            "divergence: where and why); the tables hold no peaks",
            "failed_runs": [],
        }
    reasons = []
    for member in failed[:5]:
        error = member.run.error or {}
        reasons.append(
            {
                "run": member.run.id,
                "case": member.case_index,
                "realization": member.realization,
                "title": error.get("title") or error.get("type"),
                "detail": redact(error.get("detail") or error.get("message")),
            }
        )
    first = reasons[0]["detail"] if reasons else None
    return {
        "type": "urn:sledyne:problem:runs-failed",
        "title": "Runs of the study failed",
        "detail": f"{len(failed)} of {study.n_runs} runs failed" + (f"; the first: {first}" if first else ""),
        "failed_runs": reasons,
    }


# --- what a run's error shows to whom ----------------------------------------------------------------
#
# A failed run's error holds what the worker knew: the exception's type and message and its traceback,
# with the server's file paths. Readers (anonymous, or another owner's key) see a summary: type, title
# and message with absolute paths cut to their last part; the owners of a study the run belongs to (the
# key that submitted it) see it whole; the worker's log has the traceback too.

_SUMMARY_FIELDS = ("type", "title", "detail", "worker", "attempt")
_ABSOLUTE_PATH = re.compile(r"(?<![\w.:/])(?:[A-Za-z]:)?(?:[/\\][^/\\\s'\"<>:,;()\[\]]+){2,}")


def redact(text):
    """``text`` with every absolute file path shortened to ``…/<its last part>``."""
    if not isinstance(text, str):
        return text
    return _ABSOLUTE_PATH.sub(lambda m: "…/" + re.split(r"[/\\]", m.group(0))[-1], text)


def run_error(error: dict | None, *, full: bool) -> dict | None:
    """A run's error as shown to its owner (``full``) or to any other reader (a summary, no traceback)."""
    if error is None or full:
        return error
    summary = {k: redact(error[k]) for k in _SUMMARY_FIELDS if k in error}
    if "detail" not in summary and "message" in error:
        summary["detail"] = redact(error["message"])
    if "traceback" in error:
        summary["details"] = "the traceback is shown to the study's owner and kept in the worker's log"
    return summary
