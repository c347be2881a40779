"""The service with real components: a real ``redis-server``, real Celery worker processes, the real
HTTP app under ``sledyne serve``.

* end to end: the thesis study (short rides) over HTTP, polled to success, its tables and a history,
  against the same study run by ``sledyne study`` (identical numbers);
* a worker SIGKILLed mid-study (inside the write of a result) and a new one started: the study
  completes, the lost run redone once, nothing duplicated, the numbers of an undisturbed run;
* Redis restarted (without persistence: every message lost) while a study waits: the worker
  reconnects, the recovery pass re-dispatches, the study completes;
* the same study submitted twice, concurrently: one study.
"""

from __future__ import annotations

import json
import secrets
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml
from service_support import (
    DECK,
    Processes,
    RedisServer,
    free_port,
    http_study,
    redis_or_skip,
    service_env,
    thesis_study,
    wait_for,
)

pytestmark = pytest.mark.integration


class Stack:
    """redis-server + ``sledyne serve`` + workers on one archive, all on this machine."""

    def __init__(self, tmp_path: Path):
        import httpx

        self.tmp = tmp_path
        self.data = tmp_path / "data"
        self.redis = RedisServer(free_port())
        self.redis.start()
        self.queue = f"test-{secrets.token_hex(4)}"
        self.processes = Processes(tmp_path)
        self.port = free_port()
        self.processes.start("api", [sys.executable, "-m", "cli", "serve", "--no-viewer", "--port", str(self.port),
                                     "--log-level", "warning"], self.env())  # fmt: skip
        self.http = httpx.Client(base_url=f"http://127.0.0.1:{self.port}/api/v1", timeout=30)
        wait_for(self._healthy, 60, "sledyne serve to answer")
        key = subprocess.run([sys.executable, "-m", "cli", "apikey", "create", "alice"], env=self.env(),
                             capture_output=True, text=True, check=True)  # fmt: skip
        self.headers = {"X-API-Key": key.stdout.strip()}

    def env(self, **extra) -> dict[str, str]:
        return service_env(self.data, self.redis.url, self.queue, **extra)

    def _healthy(self) -> bool:
        import httpx

        try:
            return self.http.get("/health").status_code == 200
        except httpx.HTTPError:
            return False

    def upload(self) -> str:
        r = self.http.post("/models", content=DECK.read_bytes(), headers=self.headers | {"Content-Type": "text/plain"})
        assert r.status_code in (200, 201), r.text
        return r.json()["ref"]

    def submit(self, doc: dict) -> dict:
        r = self.http.post("/studies", json=doc, headers=self.headers)
        assert r.status_code == 202, r.text
        return r.json()

    def finished_job(self, job_id: int, timeout: float = 180) -> dict:
        def done():
            job = self.http.get(f"/jobs/{job_id}").json()
            return job if job["status"] in ("succeeded", "failed", "canceled") else None

        try:
            return wait_for(done, timeout, f"job {job_id}", interval=0.25)
        except AssertionError:
            logs = "\n".join(f"--- {n}\n{self.processes.log(n)[-3000:]}" for n in list(self.processes.running))
            raise AssertionError(
                f"job {job_id} did not finish: {self.http.get(f'/jobs/{job_id}').json()}\n{logs}"
            ) from None

    def close(self) -> None:
        self.http.close()
        self.processes.stop_all()
        self.redis.stop()


@pytest.fixture
def stack(tmp_path):
    redis_or_skip()
    s = Stack(tmp_path)
    yield s
    s.close()


def archive_of(path: Path):
    from archive.settings import ArchiveSettings
    from archive.store import Archive

    return Archive.open(ArchiveSettings(data_dir=path))


def test_thesis_study_over_http_equals_the_cli(stack, tmp_path):
    stack.processes.start("worker", [sys.executable, "-m", "cli", "worker", "--concurrency", "1", "--loglevel", "warning"],
                          stack.env())  # fmt: skip
    ref = stack.upload()
    doc = thesis_study(ref)
    with ThreadPoolExecutor(2) as pool:  # the same study twice, at once: one study
        jobs = list(pool.map(stack.submit, [doc, doc]))
    assert jobs[0]["id"] == jobs[1]["id"]
    job = stack.finished_job(jobs[0]["id"])
    assert job["status"] == "succeeded"
    assert job["progress"]["done"] == job["progress"]["total"] == 6
    tables = stack.http.get(job["links"]["tables"].removeprefix("/api/v1")).json()

    spec = tmp_path / "thesis.yaml"
    spec.write_text(yaml.safe_dump(thesis_study(str(DECK))))
    cli = subprocess.run([sys.executable, "-m", "cli", "study", str(spec), "--out", str(tmp_path / "cli"), "--workers", "0",
                          "--json", "--quiet"], capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    assert cli.returncode == 0, cli.stderr
    expected = json.loads(cli.stdout)
    for name in ("cases", "slippers", "dof_names", "units", "entropy"):
        assert tables[name] == expected[name], name  # the same numbers, to the last bit

    history = stack.http.get(f"/studies/{job['id']}/cases/2/realizations/0/history?every=1&columns=t,F1_force").json()
    force = np.abs(history["columns"]["F1_force"])
    assert (
        force.max()
        == tables["cases"][2]["table2"]["F1"]["peak_force"]
        == expected["cases"][2]["table2"]["F1"]["peak_force"]
    )
    assert tables["cases"][2]["table2"]["F1"]["peak_time"] == history["columns"]["t"][int(force.argmax())]
    assert len(stack.http.get("/studies").json()["items"]) == 1


def test_a_worker_killed_mid_study_loses_nothing(stack, tmp_path):
    from archive.execute import work
    from archive.records import RunStatus
    from archive.reduce import collect

    marker = tmp_path / "paused"
    # The first worker stops inside complete_run, its result's arrays written but not committed.
    stack.processes.worker(
        "doomed", stack.env(SLEDYNE_ARCHIVE_PAUSE_AT="arrays-written", SLEDYNE_ARCHIVE_PAUSE_MARKER=str(marker))
    )
    ref = stack.upload()
    job = stack.submit(http_study(ref))
    wait_for(marker.exists, 120, "the first worker to reach the pause point")
    stack.processes.kill("doomed")  # SIGKILL to the worker and its pool child
    stack.processes.worker("rescuer", stack.env())
    job = stack.finished_job(job["id"])
    assert job["status"] == "succeeded", job

    with archive_of(stack.data) as archive:
        members = archive.study_runs(job["id"])
        assert len(members) == 4
        assert all(m.run.status == RunStatus.SUCCEEDED for m in members)
        assert sorted(m.run.attempt for m in members) == [1, 1, 1, 2]  # the lost run, redone once
        redone = next(m.run for m in members if m.run.attempt == 2)
        assert redone.provenance["attempt"] == 2
        assert len(archive.list_artifacts(run_id=redone.id, kind="run-arrays").items) == 1
        disturbed = collect(archive, job["id"])
    fresh = archive_of(tmp_path / "fresh")
    from archive.submission import submit
    from solver.study.spec import StudySpec

    doc = http_study(ref)
    doc["base"]["model"] = str(DECK)
    study, _ = submit(fresh, StudySpec.model_validate(doc), yaml.safe_dump(doc), base_dir=tmp_path)
    work(fresh, study_id=study.id)
    undisturbed = collect(fresh, study.id)
    fresh.close()
    for a, b in zip(disturbed.cases, undisturbed.cases, strict=True):
        assert a.arrays["realization"].tolist() == [0, 1, 2, 3]  # every realization once, in order
        for name in ("peak_force", "peak_time", "peak_accelerations", "strain_energy"):
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)


def test_a_study_survives_a_redis_restart(stack):
    stack.processes.worker("survivor", stack.env())
    ref = stack.upload()
    warmup = stack.submit(http_study(ref, realizations=2))
    assert stack.finished_job(warmup["id"])["status"] == "succeeded"
    stack.redis.stop()
    # Submitted while Redis is down: accepted (the database holds the study), its messages never sent.
    job = stack.submit(http_study(ref))
    assert stack.http.get("/health").json()["broker"] is False
    stack.redis.start()  # empty: nothing survived the restart
    job = stack.finished_job(job["id"])
    assert job["status"] == "succeeded"
    assert job["progress"]["done"] == 8
    assert "recovery" in stack.processes.log("survivor")  # the recovery pass re-dispatched the study
    # The same worker, reconnected, takes new work.
    again = stack.submit(http_study(ref, realizations=3))
    assert stack.finished_job(again["id"])["status"] == "succeeded"
