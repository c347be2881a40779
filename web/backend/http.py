"""``ApiBackend``: the viewer on the sledyne HTTP API (``sledyne view --api URL``, ``sledyne serve``).

Everything is read and written through ``/api/v1`` (docs/service.md): models and their documents,
studies, their runs and per-realization tables (Parquet), jobs. Writes carry the key in
``SLEDYNE_API_KEY`` as ``X-API-Key``. A refusal is the API's RFC 9457 problem document, shown as
the API words it: its title, its detail and each offending field.

The HTTP client is anything with ``requests``' ``request(method, url, …)``: by default a
``requests.Session`` (installed with viser, so the viewer needs nothing more in production, where
httpx is only a development dependency); the tests hand in httpx's — FastAPI's — ``TestClient``.

To ride a realization again the viewer takes the run's inputs verbatim and the model's document
from the API and rides it here — the same bit-identical replay the API's ``…/history`` does,
without shipping 40 columns × 5 000 samples as JSON for every chart the engineer flips through.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from solver.fe.io import FORMAT_SUFFIX, model_format
from solver.fe.model import StructuralModel
from web.backend import base
from web.backend.base import BackendError, CaseResult, JobState, ModelEntry, RideInputs, StudyData, StudyEntry

API_PREFIX = "/api/v1"
KEY_VARIABLE = "SLEDYNE_API_KEY"
TIMEOUT_S = 60.0


class ApiBackend:
    def __init__(self, url: str, *, api_key: str | None = None, client=None):
        self.url = url.rstrip("/")
        self.api_key = api_key if api_key is not None else os.environ.get(KEY_VARIABLE)
        self._timeout = {}  # a given client brings its own (TestClient refuses one)
        if client is None:
            import requests

            client, self._timeout = requests.Session(), {"timeout": TIMEOUT_S}
        self.client = client
        self._cache_dir = Path(tempfile.mkdtemp(prefix="sledyne-viewer-models-"))
        self._models = base.ModelCache()
        self._grids = base.SlipperGridMemo()

    def describe(self) -> str:
        return f"API {self.url}"

    def close(self) -> None:
        self.client.close()

    # ---- HTTP

    def _request(self, method: str, path: str, *, write: bool = False, **kwargs):
        headers = dict(kwargs.pop("headers", {}) or {})
        if write and self.api_key:
            headers["X-API-Key"] = self.api_key
        try:
            response = self.client.request(
                method, self.url + API_PREFIX + path, headers=headers, **self._timeout, **kwargs
            )
        except _transport_errors() as exc:
            raise BackendError(f"the API at {self.url} did not answer: {exc}") from None
        if response.status_code >= 400:
            raise BackendError(problem_text(response, write=write and not self.api_key))
        return response

    def _json(self, path: str, **params):
        return self._request("GET", path, params=params or None).json()

    def _all(self, path: str, **params) -> list[dict]:
        items, cursor = [], None
        while True:
            page = self._json(path, **params, **({"cursor": cursor} if cursor else {}))
            items.extend(page["items"])
            cursor = page.get("next_cursor")
            if not cursor:
                return items

    # ---- models

    def list_models(self) -> list[ModelEntry]:
        grids = self._slipper_grids_by_model()
        out = []
        for m in self._all("/models"):
            if m.get("kind") != "structural":
                continue  # a modal model has no geometry to draw
            title = f"{m.get('title') or 'model'} (API {m['id']})"
            out.append(ModelEntry(m["ref"], title, "archive", grids.get(m["ref"]), m.get("units")))
        return out

    def _slipper_grids_by_model(self) -> dict[str, dict[str, int]]:
        """Model reference → slipper grids, from the studies that rode it: a study submitted over
        HTTP names both in its spec; one run by ``sledyne study`` names a file there, and the
        archive reference only in its runs' inputs."""
        studies = {s["id"]: s for s in self._all("/studies")}
        return self._grids.by_model(studies, lambda i: self._ride_of(studies[i]), prefix="archive:")

    def _ride_of(self, study: dict) -> dict:
        """The study's ride document that names its model by archive reference (the spec's, or a run's)."""
        spec = study.get("spec") or self._json(f"/studies/{study['id']}").get("spec") or {}
        ride = spec.get("base") or {}
        if not str(ride.get("model", "")).startswith("archive:"):
            runs = self._json(f"/studies/{study['id']}/runs", limit=1)["items"]
            ride = self._json(f"/runs/{runs[0]['id']}")["inputs"].get("ride", {}) if runs else {}
        return ride

    def _model_file(self, ref: str) -> Path:
        """The model's document as a local file (fetched once per content hash)."""
        digest = ref.removeprefix("archive:")
        meta = self._json(f"/models/{digest}")
        path = self._cache_dir / f"{digest}{FORMAT_SUFFIX.get(meta.get('format'), '.bdf')}"
        if not path.exists():
            document = self._request("GET", f"/models/{digest}/document").content
            temp = path.with_suffix(path.suffix + ".tmp")
            temp.write_bytes(document)
            temp.replace(path)
        return path

    def load_model(self, key: str) -> StructuralModel:
        return self._models.load(key, self._model_file)

    def add_model(self, filename: str, content: bytes) -> ModelEntry:
        files = {"file": (Path(filename).name, content, "application/octet-stream")}
        fmt = model_format(filename)
        params = {"format": fmt} if fmt else None
        m = self._request("POST", "/models", write=True, files=files, data={"title": filename}, params=params).json()
        return ModelEntry(m["ref"], f"{m.get('title') or filename} (API {m['id']})", "uploaded", None, m.get("units"))

    # ---- studies

    def list_studies(self) -> list[StudyEntry]:
        return [
            StudyEntry(s["id"], s.get("name") or f"study {s['id']}", s["status"], s["n_cases"], s["n_runs"])
            for s in sorted(self._all("/studies"), key=lambda s: s["id"])
        ]

    def study_data(self, study_id: int) -> StudyData:
        import pyarrow.parquet as pq

        study = self._json(f"/studies/{study_id}")
        cases = {
            c["index"]: CaseResult(c["index"], dict(c["parameters"]), {})
            for c in self._all(f"/studies/{study_id}/cases")
        }
        spec = study.get("spec") or {}
        units, slippers, dofs, failures = "in-lbf-s", [], [], []
        if study["status"] in ("succeeded", "failed"):
            try:
                raw = self._request("GET", f"/studies/{study_id}/realizations", params={"format": "parquet"}).content
            except BackendError as exc:
                failures.append(str(exc))  # e.g. 409: the tables are still being made
            else:
                slippers, dofs = _split_columns(pq.read_table(io.BytesIO(raw)), cases)
        for run in self._all(f"/studies/{study_id}/runs", status="failed"):
            failures.append(base.failure_text(run.get("case"), run.get("first_realization"), run.get("error") or {}))
        first = next(iter(self._all(f"/studies/{study_id}/runs", status="succeeded")), None)
        if first is not None:
            detail = self._json(f"/runs/{first['id']}")
            units = (detail.get("summary") or {}).get("units", units)
        return StudyData(
            id=study_id,
            title=study.get("name") or f"study {study_id}",
            spec=spec,
            cases=[cases[i] for i in sorted(cases)],
            slippers=slippers,
            dof_names=dofs,
            units=units,
            entropy=int(first["seed_entropy"]) if first and first.get("seed_entropy") else None,
            failures=failures,
        )

    def ride_inputs(self, study_id: int, case: int, realization: int) -> RideInputs:
        for run in self._all(f"/studies/{study_id}/runs"):
            first, count = run.get("first_realization"), run.get("realizations")
            if run.get("case") != case or first is None or not first <= realization < first + (count or 0):
                continue
            if run["status"] != "succeeded":
                raise BackendError(f"case {case} realization {realization} has not succeeded ({run['status']})")
            detail = self._json(f"/runs/{run['id']}")
            document = dict(detail["inputs"]["ride"])
            chunk = detail["inputs"]["chunk"]
            if isinstance(document.get("model"), str) and document["model"].startswith("archive:"):
                document["model"] = str(self._model_file(document["model"]))
            return RideInputs(
                study_id=study_id,
                case=case,
                realization=realization,
                document=document,
                entropy=int(detail["seed_entropy"]),
                spawn_key=int(chunk["spawn_offset"]) + realization,
            )
        raise BackendError(f"study {study_id} has no case {case} realization {realization}")

    # ---- submitting and following

    def submit_study(self, spec: dict, model_key: str) -> JobState:
        document = json.loads(json.dumps(spec))
        document.setdefault("base", {})["model"] = model_key
        job = self._request("POST", "/studies", write=True, json=document).json()
        return job_state(job)

    def job(self, job_id: str) -> JobState:
        return job_state(self._json(f"/jobs/{job_id}"))


def _transport_errors() -> tuple[type[BaseException], ...]:
    """Connection failures of whichever HTTP library is in use (requests, or httpx in the tests)."""
    errors: list[type[BaseException]] = [OSError]
    try:
        import requests

        errors.append(requests.RequestException)
    except ImportError:
        pass
    try:
        import httpx

        errors.append(httpx.HTTPError)
    except ImportError:
        pass
    return tuple(errors)


def job_state(job: dict) -> JobState:
    status = job["status"]
    if status == "running" and job.get("stage") == "reduce":
        status = "running"  # every ride is done; the tables are being made
    error = job.get("error")
    text = None
    if error:
        text = error.get("detail") or error.get("title") or json.dumps(error)
    progress = job.get("progress") or {}
    return JobState(
        str(job["id"]), status, int(progress.get("done", 0)), int(progress.get("total", 0)), int(job["id"]), text
    )


def problem_text(response, *, write: bool = False) -> str:
    """An error response as the API words it: the problem's title and detail, and each field."""
    try:
        doc = response.json()
    except ValueError:
        return f"HTTP {response.status_code}: {response.text[:300]}"
    if not isinstance(doc, dict):
        return f"HTTP {response.status_code}: {doc}"
    parts = [f"{doc.get('title') or 'HTTP ' + str(response.status_code)} ({response.status_code})"]
    if doc.get("detail"):
        parts.append(str(doc["detail"]))
    fields = [f"{e.get('field')}: {e.get('detail')}" for e in doc.get("errors") or [] if isinstance(e, dict)]
    if fields and not doc.get("detail"):
        parts.append("; ".join(fields))
    text = ": ".join(parts)
    if write and response.status_code == 401:
        text += f" (the viewer sends the key in {KEY_VARIABLE})"
    return text


def _split_columns(table, cases: dict[int, CaseResult]) -> tuple[list[str], list[str]]:
    """The per-realization table (archive.reduce.results_table) back into per-case arrays."""
    columns = table.column_names
    slippers = sorted({c.split(".")[0] for c in columns if c.endswith(".peak_force")})
    dofs = []
    if slippers:
        prefix = slippers[0] + "."
        dofs = [c[len(prefix) : -2] for c in columns if c.startswith(prefix) and c.endswith("dd")]
    data = {name: np.asarray(table.column(name).to_numpy(zero_copy_only=False)) for name in columns}
    for index, case in cases.items():
        rows = np.flatnonzero(data["case"] == index)
        rows = rows[np.argsort(data["realization"][rows])]
        if not rows.size:
            continue

        def per_slipper(quantity, rows=rows):
            return np.stack([data[f"{s}.{quantity}"][rows].astype(float) for s in slippers], axis=1)

        case.arrays = {
            "peak_force": per_slipper("peak_force"),
            "peak_time": per_slipper("peak_time"),
            "strain_energy": per_slipper("strain_energy"),
            "impacts": per_slipper("impacts"),
            "contact_fraction": per_slipper("contact_fraction"),
            "peak_accelerations": np.stack([per_slipper(f"{d}dd") for d in dofs], axis=2),
            "max_node_acceleration": data["max_node_acceleration"][rows].astype(float),
            "status": np.where(data["status"][rows] == "succeeded", 0, 1),
            "realization": data["realization"][rows].astype(np.int64),
            "spawn_key": data["spawn_key"][rows].astype(np.int64),
        }
    return slippers, dofs
