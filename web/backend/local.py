"""``LocalBackend``: the viewer on a result archive directory (``sledyne view --data DIR``).

Models are the archive's (stored by content hash) plus the bundled examples; studies are read
with ``archive.reduce.collect``. A study submitted from the form is planned into the archive by
``archive.submission.submit`` and run here, in a background thread, by the same ``archive.execute.work``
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

from archive.inputs import run_input
from archive.references import MODEL_REF
from solver.fe.io import DECK_SUFFIXES, MODEL_FORMATS, load_model
from solver.fe.model import StructuralModel
from web.backend import base
from web.backend.base import BackendError, CaseResult, JobState, ModelEntry, RideInputs, StudyData, StudyEntry

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"
EXAMPLE = "example:"
FIRST_EXAMPLE = "mx_forebody_a.bdf"  # the thesis's sled: the model the viewer opens first
ARCHIVED = MODEL_REF
JOB_PREFIX = "local-"


class LocalBackend:
    def __init__(self, data_dir: Path, *, examples_dir: Path | None = EXAMPLES_DIR):
        self.data_dir = Path(data_dir)
        self.examples_dir = examples_dir if examples_dir and examples_dir.is_dir() else None
        self._models = base.ModelCache()
        self._lock = threading.Lock()  # guards the runners
        self._runners: dict[int, threading.Thread] = {}
        self._runner_errors: dict[int, str] = {}
        self._grids = base.SlipperGridMemo()

    @cached_property
    def archive(self):
        from archive.settings import ArchiveSettings
        from archive.store import Archive

        try:
            self.data_dir.mkdir(parents=True, exist_ok=True)
            return Archive.open(ArchiveSettings(data_dir=self.data_dir))
        except Exception as exc:  # a file, a corrupt database, no permission: said on every panel that asks
            raise BackendError(unreadable(self.data_dir, exc)) from None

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
        for path in sorted(self.examples_dir.iterdir(), key=lambda p: (p.name != FIRST_EXAMPLE, p.name)):
            if path.suffix.lower() in DECK_SUFFIXES:
                yield ModelEntry(
                    EXAMPLE + path.name, f"{path.name} (bundled example)", "bundled example", grids.get(path.name)
                )

    def _archived_slipper_grids(self) -> dict[str, dict[str, int]]:
        """Model key → the slipper grids a study of the archive rode it on (the first study that did)."""
        return self._grids.by_model((s.id for s in _all(self.archive.list_studies)), self._first_ride)

    def _first_ride(self, study_id: int) -> dict:
        runs = self.archive.study_runs(study_id)
        return run_input(runs[0].run.inputs, "ride") if runs else {}

    def model_path(self, key: str) -> Path:
        if key.startswith(EXAMPLE) and self.examples_dir is not None:
            path = self.examples_dir / key[len(EXAMPLE) :]
            if path.is_file():
                return path
        if key.startswith(ARCHIVED):
            from archive.materialize import materialize_model
            from archive.store import NotFoundError

            try:
                return materialize_model(self.archive, key[len(ARCHIVED) :])
            except NotFoundError:
                pass
        raise BackendError(f"no model {key!r} in {self.describe()}")

    def load_model(self, key: str) -> StructuralModel:
        return self._models.load(key, self.model_path)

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
        self._models.keep(key, model)
        return ModelEntry(key, f"{filename} (archive {record.id})", "uploaded", None, model.units)

    # ---- studies

    def list_studies(self) -> list[StudyEntry]:
        return [
            StudyEntry(s.id, s.title or f"study {s.id}", str(s.status), s.n_cases, s.n_runs)
            for s in _all(self.archive.list_studies)
        ]

    def study_data(self, study_id: int) -> StudyData:
        from archive.reduce import collect
        from archive.store import NotFoundError

        try:
            results = collect(self.archive, study_id)
        except NotFoundError:
            raise BackendError(f"no study {study_id} in {self.describe()}") from None
        failures = [
            base.failure_text(c.index, f["realization"], f["error"]) for c in results.cases for f in c.failed_runs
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
        from archive.materialize import ride_document
        from archive.records import RunStatus
        from archive.replay import locate

        where = locate(self.archive, study_id, case, realization)
        if where is None:
            raise BackendError(f"study {study_id} has no case {case} realization {realization}")
        if where.run.status != RunStatus.SUCCEEDED:
            raise BackendError(f"case {case} realization {realization} has not succeeded ({where.run.status})")
        return RideInputs(
            study_id=study_id,
            case=case,
            realization=realization,
            document=ride_document(self.archive, where.ride),
            entropy=where.entropy,
            spawn_key=where.spawn,
        )

    # ---- submitting and following a study

    def submit_study(self, spec: dict, model_key: str) -> JobState:
        from archive.submission import StudyInputError, submit
        from solver.study.spec import StudySpec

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
        from archive.execute import work
        from archive.reduce import reduce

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
            rides = run_input(member.run.inputs, "chunk")["count"]
            total += rides
            done += rides if str(member.run.status) in ("succeeded", "failed", "canceled") else 0
        status = str(study.status)
        runner = self._runners.get(study_id)
        if status in ("succeeded", "failed") and runner is not None and runner.is_alive():
            status = "running"  # the runs are done; the reduce step (the Parquet table) is not yet
        error = self._runner_errors.get(study_id)
        if status == "failed" and error is None:
            failed = self.archive.study_runs(study_id, status="failed")
            error = base.error_text(failed[0].run.error) if failed else "a run failed"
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
        hit = base.ridden_on(ride)
        if hit is not None:
            out.setdefault(Path(hit[0]).name, hit[1])
    return out


def _validation_text(exc: ValidationError) -> str:
    return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors()[:5])


def unreadable(data_dir: Path, exc: Exception) -> str:
    """Why the archive in ``data_dir`` cannot be opened, in one line (the database driver's first)."""
    reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    reason = reason.split(" [SQL:")[0].strip()
    return (
        f"cannot open the archive in {data_dir.resolve()}: {reason}. Is it a sledyne archive "
        "(a directory made by `sledyne study --out DIR`)?"
    )
