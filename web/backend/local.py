"""``LocalBackend``: the viewer on a result archive directory (``sledyne view --data DIR``).

Models are the archive's (stored by content hash) plus the bundled examples; studies are read
with ``worker.studies.collect``. A study submitted from the form is planned into the archive by
``worker.studies.submit`` and run here, in a background thread, by the same ``worker.execute.work``
loop the Celery workers and ``sledyne study`` run; its job is the study itself, followed through
the archive's run states.
"""

from __future__ import annotations

import json
import threading
from functools import cached_property
from pathlib import Path

import yaml
from pydantic import ValidationError

from solver.fe.io import DECK_SUFFIXES, MODEL_FORMATS, load_model
from solver.fe.model import StructuralModel
from web.backend import (
    BackendError,
    CaseResult,
    JobState,
    ModelEntry,
    RideInputs,
    StudyData,
    StudyEntry,
)

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"
EXAMPLE = "example:"
ARCHIVED = "archive:"
JOB_PREFIX = "local-"


class LocalBackend:
    def __init__(self, data_dir: Path, *, examples_dir: Path | None = EXAMPLES_DIR):
        self.data_dir = Path(data_dir)
        self.examples_dir = examples_dir if examples_dir and examples_dir.is_dir() else None
        self._models: dict[str, StructuralModel] = {}
        self._lock = threading.Lock()
        self._runners: dict[int, threading.Thread] = {}
        self._runner_errors: dict[int, str] = {}
        self._ridden_on: dict[int, tuple[str, dict[str, int]] | None] = {}  # study id → (model key, slipper grids)

    @cached_property
    def archive(self):
        from archive.settings import ArchiveSettings
        from archive.store import Archive

        self.data_dir.mkdir(parents=True, exist_ok=True)
        return Archive.open(ArchiveSettings(data_dir=self.data_dir))

    def describe(self) -> str:
        return f"archive {self.data_dir.resolve()}"

    def close(self) -> None:
        if "archive" in self.__dict__:
            self.archive.close()

    # ---- models

    def list_models(self) -> list[ModelEntry]:
        out = list(self._examples())
        grids = self._archived_slipper_grids()
        for record in _all(self.archive.list_models):
            key = ARCHIVED + record.content_hash
            title = record.title or f"model {record.id}"
            out.append(ModelEntry(key, f"{title} (archive {record.id})", "archive", grids.get(key), record.units))
        return out

    def _examples(self):
        if self.examples_dir is None:
            return
        grids = _example_slipper_grids(self.examples_dir)
        for path in sorted(self.examples_dir.iterdir()):
            if path.suffix.lower() in DECK_SUFFIXES:
                yield ModelEntry(
                    EXAMPLE + path.name, f"{path.name} (bundled example)", "bundled example", grids.get(path.name)
                )

    def _archived_slipper_grids(self) -> dict[str, dict[str, int]]:
        """Model key → the slipper grids a study of the archive rode it on (the first study that did)."""
        out: dict[str, dict[str, int]] = {}
        for study in _all(self.archive.list_studies):
            if study.id not in self._ridden_on:  # a study's inputs never change: read them once
                runs = self.archive.study_runs(study.id)
                ride = json.loads(runs[0].run.inputs["ride"]) if runs else {}
                model, slippers = ride.get("model"), (ride.get("slippers") or {}).get("grids")
                ok = isinstance(model, str) and isinstance(slippers, dict)
                self._ridden_on[study.id] = (model, {k: int(v) for k, v in slippers.items()}) if ok else None
            hit = self._ridden_on[study.id]
            if hit is not None:
                out.setdefault(hit[0], hit[1])
        return out

    def model_path(self, key: str) -> Path:
        if key.startswith(EXAMPLE) and self.examples_dir is not None:
            path = self.examples_dir / key[len(EXAMPLE) :]
            if path.is_file():
                return path
        if key.startswith(ARCHIVED):
            from archive.store import NotFoundError
            from worker.execute import materialize_model

            try:
                return materialize_model(self.archive, key[len(ARCHIVED) :])
            except NotFoundError:
                pass
        raise BackendError(f"no model {key!r} in {self.describe()}")

    def load_model(self, key: str) -> StructuralModel:
        with self._lock:
            if key in self._models:
                return self._models[key]
        from solver.fe.errors import ModelError

        try:
            model = load_model(self.model_path(key))
        except ModelError as exc:
            raise BackendError(str(exc)) from None
        with self._lock:
            self._models[key] = model
        return model

    def add_model(self, filename: str, content: bytes) -> ModelEntry:
        """Store an uploaded deck in the archive (after checking that it reads as a model)."""
        import tempfile

        from solver.fe.errors import ModelError

        suffix = Path(filename).suffix.lower()
        if suffix not in MODEL_FORMATS:
            raise BackendError(f"{filename}: not a model file (known: {' '.join(MODEL_FORMATS)})")
        text = content.decode("utf-8", errors="replace")
        with tempfile.TemporaryDirectory() as tmp:
            probe = Path(tmp) / f"upload{suffix}"
            probe.write_text(text)
            try:
                model = load_model(probe)
            except ModelError as exc:
                raise BackendError(f"{filename}: {exc}") from None
        record = self.archive.put_model(text, MODEL_FORMATS[suffix], title=filename, units=model.units)
        key = ARCHIVED + record.content_hash
        with self._lock:
            self._models[key] = model
        return ModelEntry(key, f"{filename} (archive {record.id})", "uploaded", None, model.units)

    # ---- studies

    def list_studies(self) -> list[StudyEntry]:
        return [
            StudyEntry(s.id, s.title or f"study {s.id}", str(s.status), s.n_cases, s.n_runs)
            for s in _all(self.archive.list_studies)
        ]

    def study_data(self, study_id: int) -> StudyData:
        from archive.store import NotFoundError
        from worker.studies import collect

        try:
            results = collect(self.archive, study_id)
        except NotFoundError:
            raise BackendError(f"no study {study_id} in {self.describe()}") from None
        failures = [
            f"case {c.index}, realizations from {f['realization']}: {_error_text(f['error'])}"
            for c in results.cases
            for f in c.failed_runs
        ]
        return StudyData(
            id=study_id,
            title=results.spec.name,
            spec=results.spec.model_dump(mode="json"),
            cases=[CaseResult(c.index, dict(c.parameters), c.arrays) for c in results.cases],
            slippers=list(results.slippers),
            dof_names=list(results.dof_names),
            units=results.units,
            entropy=results.entropy,
            failures=failures,
        )

    def ride_inputs(self, study_id: int, case: int, realization: int) -> RideInputs:
        from archive.records import RunStatus
        from worker.execute import ride_document

        for member in self.archive.study_runs(study_id):
            if member.case_index != case:
                continue
            inputs = {name: json.loads(text) for name, text in member.run.inputs.items()}
            chunk = inputs["chunk"]
            if not chunk["first_realization"] <= realization < chunk["first_realization"] + chunk["count"]:
                continue
            if member.run.status != RunStatus.SUCCEEDED:
                raise BackendError(f"case {case} realization {realization} has not succeeded ({member.run.status})")
            return RideInputs(
                study_id=study_id,
                case=case,
                realization=realization,
                document=ride_document(self.archive, inputs),
                entropy=int(member.run.seed_entropy),
                spawn_key=int(chunk["spawn_offset"]) + realization,
            )
        raise BackendError(f"study {study_id} has no case {case} realization {realization}")

    # ---- submitting and following a study

    def submit_study(self, spec: dict, model_key: str) -> JobState:
        from solver.study.spec import StudySpec
        from worker.studies import StudyInputError, submit

        document = json.loads(json.dumps(spec))
        document.setdefault("base", {})["model"] = str(self.model_path(model_key).resolve())
        try:
            parsed = StudySpec.model_validate(document)
        except ValidationError as exc:
            raise BackendError(_validation_text(exc)) from None
        text = yaml.safe_dump(document, sort_keys=False)
        try:
            study, _ = submit(self.archive, parsed, text, base_dir=self.data_dir)
        except (StudyInputError, ValueError) as exc:
            raise BackendError(str(exc)) from None
        self._run_in_background(study.id)
        return self.job(JOB_PREFIX + str(study.id))

    def _run_in_background(self, study_id: int) -> None:
        with self._lock:
            runner = self._runners.get(study_id)
            if runner is not None and runner.is_alive():
                return
            runner = threading.Thread(target=self._execute, args=(study_id,), name=f"study-{study_id}", daemon=True)
            self._runners[study_id] = runner
        runner.start()

    def _execute(self, study_id: int) -> None:
        from worker.execute import work
        from worker.studies import reduce

        try:
            work(self.archive, study_id=study_id)
            reduce(self.archive, study_id)
        except Exception as exc:  # shown on the job: a runner that dies must say why
            self._runner_errors[study_id] = f"{type(exc).__name__}: {exc}"

    def job(self, job_id: str) -> JobState:
        from archive.store import NotFoundError

        if not job_id.startswith(JOB_PREFIX) or not job_id[len(JOB_PREFIX) :].isdigit():
            raise BackendError(f"no job {job_id!r}")
        study_id = int(job_id[len(JOB_PREFIX) :])
        try:
            study = self.archive.get_study(study_id)
        except NotFoundError:
            raise BackendError(f"no job {job_id!r}") from None
        # Progress in rides, as the API counts it: the realizations of the runs that are done.
        done = total = 0
        for member in self.archive.study_runs(study_id):
            rides = json.loads(member.run.inputs["chunk"])["count"]
            total += rides
            done += rides if str(member.run.status) in ("succeeded", "failed", "canceled") else 0
        status = str(study.status)
        runner = self._runners.get(study_id)
        if status in ("succeeded", "failed") and runner is not None and runner.is_alive():
            status = "running"  # the runs are done; the reduce step (the Parquet table) is not yet
        error = self._runner_errors.get(study_id)
        if status == "failed" and error is None:
            failed = self.archive.study_runs(study_id, status="failed")
            error = _error_text(failed[0].run.error) if failed else "a run failed"
        return JobState(job_id, status, done, total, study_id, error)


def _all(listing) -> list:
    """Every item of a paged archive listing."""
    items, cursor = [], None
    while True:
        page = listing(cursor=cursor)
        items.extend(page.items)
        if page.next_cursor is None:
            return items
        cursor = page.next_cursor


def _example_slipper_grids(folder: Path) -> dict[str, dict[str, int]]:
    """Deck name → slipper grids, from the ride and study specs shipped beside it."""
    out: dict[str, dict[str, int]] = {}
    for spec in sorted(folder.glob("*.yaml")):
        try:
            doc = yaml.safe_load(spec.read_text())
        except yaml.YAMLError:
            continue
        ride = doc.get("base", doc) if isinstance(doc, dict) else None
        if not isinstance(ride, dict):
            continue
        model, grids = ride.get("model"), (ride.get("slippers") or {}).get("grids")
        if isinstance(model, str) and isinstance(grids, dict):
            out.setdefault(Path(model).name, {k: int(v) for k, v in grids.items()})
    return out


def _error_text(error) -> str:
    if isinstance(error, dict):
        return str(error.get("message") or error.get("detail") or error)
    return str(error)


def _validation_text(exc: ValidationError) -> str:
    return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors()[:5])
