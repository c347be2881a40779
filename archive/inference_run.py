"""The task body of a calibration or model-update job: the library call the CLI makes, on the
archive's copy of the model, with a heartbeat that carries the job's progress.

* ``calibration``: the document is a calibration spec (``sledyne calibrate SPEC``) whose ride names
  its sled as ``archive:<sha256>``; the model is materialized as a local file and
  ``solver.ride.calibrate.calibrate`` is called as ``cli/calibrate.py`` calls it, with a progress
  callback (the stage, search or profile, and the candidates evaluated). The report is the
  same JSON as ``sledyne calibrate --json`` (the materialized file's path in the ride's notes is
  given back as the ``archive:`` name).
* ``update``: ``{model: archive:<sha256>, targets: {…}}``; ``solver.fe.update.update_model`` as
  ``cli/update.py`` calls it, with a progress callback (residual evaluations of ``max_iterations``);
  the report is ``sledyne update --json``'s, and the updated deck is written as ``--out`` writes it.

Progress is kept in memory and written by the heartbeat thread (one small write every
``heartbeat_s``, not one per evaluation). A heartbeat refused (the job was canceled, reaped or taken
over) stops the computation at its next evaluation (the callback raises); the evaluation under way
(one candidate's ensembles, one modal solve) finishes first. A failure is stored with
where (the stage, and the field for a refused input) and why (type, message, traceback).
"""

from __future__ import annotations

import json
import logging
import tempfile
import threading
import time
import traceback
from pathlib import Path

from archive.execute import Heartbeat
from archive.identity import json_safe
from archive.inference import InferenceJobs
from archive.materialize import materialize_model, ride_document
from archive.references import is_model_ref, referenced_hash

log = logging.getLogger(__name__)


class _Canceled(Exception):  # noqa: N818 - a signal, not an error
    """The job is no longer this worker's: stop computing."""


class _Progress:
    """The job's latest progress, set by the computation and read by the heartbeat thread."""

    def __init__(self, stage: str):
        self._lock = threading.Lock()
        self.started = time.monotonic()
        self.value: dict = {"stage": stage}

    def set(self, **values) -> None:
        with self._lock:
            self.value = {**self.value, **values}

    def snapshot(self) -> dict:
        with self._lock:
            return {**self.value, "elapsed_s": round(time.monotonic() - self.started, 3)}


class _Beats:
    """What ``archive.execute.Heartbeat`` calls each beat: the job's heartbeat, with its progress."""

    def __init__(self, jobs: InferenceJobs, progress: _Progress):
        self.jobs, self.progress = jobs, progress

    def heartbeat(self, job_id: int, worker: str) -> bool:
        return self.jobs.heartbeat(job_id, worker, self.progress.snapshot())


def report_text(report: dict) -> str:
    """The report as ``sledyne … --json`` prints it (compact, ASCII, no NaN: null)."""
    return json.dumps(json_safe(report), indent=None, separators=(",", ":"), allow_nan=False)


def execute_job(archive, job_id: int, worker: str, *, threads: int | None = None, heartbeat_s: float = 5.0) -> bool:
    """Compute a claimed job to its report (True), or mark it failed with where and why (False);
    False too when it stopped being this worker's meanwhile (nothing is stored then)."""
    jobs = InferenceJobs(archive)
    job = jobs.get(job_id)
    progress = _Progress("preparing" if job.kind == "calibration" else "updating")
    try:
        with Heartbeat(_Beats(jobs, progress), job_id, worker, heartbeat_s) as beat:
            if job.kind == "calibration":
                text, output = _calibrate(archive, job.document, threads, progress, beat)
            else:
                text, output = _update(archive, job.document, progress, beat)
        if not beat.alive:
            return False
        progress.set(stage="done")
        return jobs.complete(job_id, worker, text, output, progress.snapshot())
    except _Canceled:
        return False
    except Exception as exc:  # a job must end failed with where and why, never be lost
        log.error("%s job %s failed: %s: %s", job.kind, job_id, type(exc).__name__, exc, exc_info=True)
        jobs.fail(job_id, worker, failure(exc, progress.snapshot().get("stage")))
        return False


def failure(exc: BaseException, stage: str | None) -> dict:
    """Where and why: the stage, the input field a refusal names, the type, message and traceback."""
    error = {
        "type": type(exc).__name__,
        "title": f"the job failed while {stage}" if stage else "the job failed",
        "detail": str(exc),
        "where": stage,
        "traceback": traceback.format_exc(limit=8),
    }
    field = getattr(exc, "field", None)
    if field:
        error["field"] = field
    return error


# --- calibration ------------------------------------------------------------------------------------


def _calibrate(archive, document: dict, threads: int | None, progress: _Progress, beat: Heartbeat) -> tuple[str, None]:
    from solver.ride.calibrate import CalibrationSpec, calibrate

    ride = dict(document["ride"])
    local = ride_document(archive, ride)
    spec = CalibrationSpec.model_validate({k: v for k, v in document.items() if k != "name"} | {"ride": local})
    progress.set(stage="preparing", realizations=spec.ride.get("realizations"), evaluations=0)

    def report(p: dict) -> None:  # after every candidate's ensembles
        if not beat.alive:
            raise _Canceled
        progress.set(stage=p.get("stage"), evaluations=p.get("evaluations"), values=p.get("values"),
                     log_likelihood=p.get("log_likelihood"))  # fmt: skip

    result = calibrate(spec, Path(archive.settings.data_dir), threads=threads, progress=report)
    text = report_text(result)
    for name in ("model", "modal_model"):  # the server's file name back to the name the client gave
        if is_model_ref(ride.get(name)):
            text = text.replace(json.dumps(local[name])[1:-1], ride[name])
    return text, None


# --- model update -----------------------------------------------------------------------------------


def structural_model(archive, ref: str):
    """The archived structural model an ``archive:<sha256>`` names, read as the CLI reads a deck."""
    from solver.fe.io import load_model

    return load_model(materialize_model(archive, referenced_hash(ref)))


def _update(archive, document: dict, progress: _Progress, beat: Heartbeat) -> tuple[str, str]:
    from solver.fe.bdf.writer import write_bdf
    from solver.fe.update import UpdateSpec, update_model

    spec = UpdateSpec.model_validate(document["targets"])
    progress.set(stage="reading the model")
    model = structural_model(archive, document["model"])
    progress.set(stage="updating", evaluations=0, max_evaluations=spec.max_iterations)

    def report(p: dict) -> None:
        if not beat.alive:
            raise _Canceled
        progress.set(**p)

    result = update_model(model, spec, progress=report)
    progress.set(stage="writing the deck")
    title = model.title or archive.get_model(referenced_hash(document["model"])).title or "model"
    with tempfile.TemporaryDirectory(prefix="sledyne-update-") as tmp:
        path = Path(tmp) / "updated.bdf"
        write_bdf(result.model, path, solution="modes", title=f"{title} (updated)")
        deck = path.read_text()
    return report_text(result.as_json()), deck
