"""Fairness between owners (issue 17): one owner's big study no longer holds every worker while another
owner's small one waits — workers claim the owners' chunks in turn (``archive.fairness``); a
submission rate limit per owner, counted in Redis (429 with ``Retry-After``); and a quota of queued and
running rides per owner (429 naming it and the owner's usage).

The scheduler's order is tested by claiming directly (``Archive.claim_fair``), deterministically, on
SQLite and PostgreSQL; the rate limit against a real ``redis-server`` with a controlled clock."""

from __future__ import annotations

import numpy as np
import pytest
from service_support import RedisServer, api_client, free_port, http_study, redis_or_skip, upload_deck

from api.fairness import SubmitRate
from api.keys import create_key
from api.settings import ApiSettings
from archive.execute import execute, work, work_fairly
from archive.fairness import Turns, fair_order
from archive.records import RunStatus
from archive.reduce import collect, reduce

PROBLEM = "application/problem+json"


@pytest.fixture
def api(settings):
    """(client, alice's headers, bob's headers, the model's ref) on a fresh archive, broker recorded."""
    with api_client(settings.data_dir, database_url=settings.database_url) as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        yield client, {"X-API-Key": key}, {"X-API-Key": bob}, upload_deck(client, key)["ref"]


def submit(client, headers, doc) -> dict:
    r = client.post("/api/v1/studies", json=doc, headers=headers)
    assert r.status_code == 202, r.text
    return r.json()


def chunks(ref: str, realizations: int, seed: int, cases: int = 2) -> dict:
    """A study of ``cases`` × ``realizations`` one-realization chunks; its own seed, so that no two
    studies of a test share a run."""
    doc = http_study(ref, realizations=realizations, chunk=1)
    doc["grid"][0]["values"] = doc["grid"][0]["values"][:cases]
    doc["seed"] = seed
    return doc


def owner_of(archive, run_id: int) -> str:
    (study_id,) = archive.run_studies([run_id])
    return archive.get_study(study_id).owner


def done(archive, run) -> None:
    """Finish a claimed run without riding it (the scheduler's order is all these tests look at)."""
    archive.complete_run(run.id, {"realizations": 1})


# --- the scheduler: owners in turn -----------------------------------------------------------------


def test_fair_order_is_fewest_running_then_least_recently_served_then_oldest():
    heads = {"alice": 1, "bob": 40, "carol": 50}
    assert fair_order(heads, {}, {}) == ["alice", "bob", "carol"]  # nobody served: submission order
    assert fair_order(heads, {"alice": 2, "bob": 1}, {}) == ["carol", "bob", "alice"]
    assert fair_order(heads, {}, {"alice": 3, "bob": 1}) == ["carol", "bob", "alice"]
    turns = Turns()
    for owner in ("bob", "alice"):
        turns.serve(owner)
    assert fair_order(heads, {"carol": 1}, turns.served) == ["bob", "alice", "carol"]


def test_one_worker_takes_the_second_owners_chunk_before_the_first_owners_last(api):
    """Alice's 8-chunk study, then Bob's one-chunk study: Bob's chunk is the second one claimed (it
    used to be the ninth), and Alice's study then goes on to the end."""
    client, alice, bob, ref = api
    archive = client.app.state.archive
    big = submit(client, alice, chunks(ref, 4, seed=1))
    assert big["progress"]["runs"]["queued"] == 8
    first = archive.claim_fair("w1", turns := Turns())
    submit(client, bob, chunks(ref, 1, seed=2, cases=1))
    done(archive, first)
    order = [owner_of(archive, first.id)]
    while (run := archive.claim_fair("w1", turns)) is not None:
        order.append(owner_of(archive, run.id))
        done(archive, run)
    assert order == ["alice", "bob"] + ["alice"] * 7


def test_two_workers_busy_with_one_owner_give_the_next_slot_to_the_other(api):
    client, alice, bob, ref = api
    archive = client.app.state.archive
    submit(client, alice, chunks(ref, 4, seed=1))
    w1, w2 = Turns(), Turns()
    a1, a2 = archive.claim_fair("w1", w1), archive.claim_fair("w2", w2)  # both slots on Alice's study
    submit(client, bob, chunks(ref, 2, seed=2))
    done(archive, a1)
    b1 = archive.claim_fair("w1", w1)
    assert owner_of(archive, b1.id) == "bob"  # at the first free slot
    done(archive, a2)
    a3 = archive.claim_fair("w2", w2)
    assert owner_of(archive, a3.id) == "alice"  # one slot each: Bob holds one already
    done(archive, b1)
    assert owner_of(archive, archive.claim_fair("w1", w1).id) == "bob"


def test_one_owners_studies_go_oldest_run_first_and_canceled_ones_are_skipped(api):
    client, alice, bob, ref = api
    archive = client.app.state.archive
    older = submit(client, alice, chunks(ref, 2, seed=1))
    newer = submit(client, alice, chunks(ref, 1, seed=2, cases=1))
    canceled = submit(client, bob, chunks(ref, 3, seed=3))
    assert client.post(f"/api/v1/jobs/{canceled['id']}/cancel", headers=bob).status_code == 202
    turns, claimed = Turns(), []
    while (run := archive.claim_fair("w", turns)) is not None:
        claimed.append(archive.run_studies([run.id]))
        done(archive, run)
    assert claimed == [[older["id"]]] * 4 + [[newer["id"]]]


def test_interleaved_chunks_give_the_numbers_of_each_study_ridden_alone(api, tmp_path):
    """Really ridden: Alice's and Bob's studies worked off together by the workers' loop, Bob's first
    chunk second; each study's arrays bit for bit those of the study worked off alone."""
    client, alice, bob, ref = api
    archive = client.app.state.archive
    specs = {"alice": chunks(ref, 2, seed=1), "bob": chunks(ref, 1, seed=2, cases=1)}
    mine = submit(client, alice, specs["alice"])
    first = archive.claim_fair("w", turns := Turns())
    assert execute(archive, first.id, "w")  # Alice's first chunk ridden; then Bob submits
    his = submit(client, bob, specs["bob"])
    executed = [first.id, *work_fairly(archive, turns, worker="w")]
    assert [owner_of(archive, run_id) for run_id in executed] == ["alice", "bob", "alice", "alice", "alice"]
    for study in (mine, his):
        reduce(archive, study["id"])
        assert client.get(f"/api/v1/jobs/{study['id']}").json()["status"] == "succeeded"

    with api_client(tmp_path / "alone") as (other, key, _):
        upload_deck(other, key)
        for owner, study in (("alice", mine), ("bob", his)):
            alone = submit(other, {"X-API-Key": key}, specs[owner])
            work(other.app.state.archive, study_id=alone["id"])
            together, apart = collect(archive, study["id"]), collect(other.app.state.archive, alone["id"])
            for a, b in zip(together.cases, apart.cases, strict=True):
                for name in ("peak_force", "peak_time", "peak_accelerations", "strain_energy"):
                    np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=f"{owner} {name}")
    assert all(m.run.status == RunStatus.SUCCEEDED for m in archive.study_runs(mine["id"]))


# --- the submission rate limit -----------------------------------------------------------------------


@pytest.fixture
def redis_url():
    redis_or_skip()
    server = RedisServer(free_port())
    server.start()
    yield server.url
    server.stop()


class Clock:
    def __init__(self, now: float):
        self.now = now

    def __call__(self) -> float:
        return self.now


def test_submissions_beyond_the_rate_are_429_with_retry_after_until_the_window_ends(tmp_path, redis_url):
    clock = Clock(1_200_020.0)  # 20 s into a 60 s window (windows start at multiples of 60 s)
    with api_client(tmp_path / "data") as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        limits = ApiSettings(data_dir=tmp_path / "data", broker_url=redis_url, submit_rate=2, submit_rate_window_s=60)
        client.app.state.submit_rate = SubmitRate(limits, clock=clock)
        ref = upload_deck(client, key)["ref"]
        alice = {"X-API-Key": key}
        for n in (1, 2):
            submit(client, alice, http_study(ref, realizations=n))
        r = client.post("/api/v1/studies", json=http_study(ref, realizations=3), headers=alice)
        assert r.status_code == 429, r.text
        assert r.headers["content-type"] == PROBLEM
        assert r.headers["retry-after"] == "40"
        body = r.json()
        assert body["type"] == "urn:sledyne:problem:rate-limited"
        assert (body["limit"], body["rate"], body["window_s"], body["retry_after_s"]) == (
            "SLEDYNE_SUBMIT_RATE",
            2,
            60,
            40,
        )
        assert "2 times per 60 s" in body["detail"]
        # The same for a re-run (a submission too); other owners have rates of their own.
        assert client.post("/api/v1/studies/1/rerun", headers=alice).status_code == 429
        submit(client, {"X-API-Key": bob}, http_study(ref, realizations=3))
        clock.now = 1_200_059.5
        assert (
            client.post("/api/v1/studies", json=http_study(ref, realizations=3), headers=alice).headers["retry-after"]
            == "1"
        )  # rounded up: never 0
        clock.now = 1_200_060.0  # the next window
        submit(client, alice, http_study(ref, realizations=3))
        assert len(client.get("/api/v1/studies").json()["items"]) == 4


def test_api_processes_count_into_one_window(tmp_path, redis_url):
    """Two API processes (two limiters on one Redis) share the owner's count."""
    settings = ApiSettings(data_dir=tmp_path, broker_url=redis_url, submit_rate=3, submit_rate_window_s=10)
    clock = Clock(500.0)
    first, second = SubmitRate(settings, clock=clock), SubmitRate(settings, clock=clock)
    first.check("alice")
    second.check("alice")
    first.check("alice")
    with pytest.raises(Exception) as refused:
        second.check("alice")
    assert (refused.value.status, refused.value.headers["Retry-After"]) == (429, "10")
    clock.now = 510.0
    second.check("alice")


def test_an_unreachable_redis_does_not_stop_submissions(tmp_path):
    settings = ApiSettings(data_dir=tmp_path, broker_url="redis://127.0.0.1:9/0", submit_rate=1)
    rate = SubmitRate(settings)
    for _ in range(3):
        rate.check("alice")  # not enforced (logged), as publishing is not while the broker is down


# --- the quota of queued and running rides ----------------------------------------------------------


def test_a_submission_past_the_owners_ride_quota_is_429_naming_quota_and_usage(tmp_path):
    with api_client(tmp_path / "data", ride_quota=10) as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        ref = upload_deck(client, key)["ref"]
        alice = {"X-API-Key": key}
        first = submit(client, alice, http_study(ref, realizations=4))  # 2 cases × 4 = 8 rides
        r = client.post("/api/v1/studies", json=http_study(ref, realizations=2), headers=alice)  # 4 more
        assert r.status_code == 429, r.text
        assert r.headers["content-type"] == PROBLEM
        assert r.headers["retry-after"] == "30"
        body = r.json()
        assert body["type"] == "urn:sledyne:problem:quota-exceeded"
        assert (body["quota"], body["limit"], body["usage"], body["requested"], body["unit"]) == (
            "SLEDYNE_RIDE_QUOTA", 10, 8, 4, "rides"
        )  # fmt: skip
        assert "has 8 rides queued or running" in body["detail"]
        assert len(client.get("/api/v1/studies").json()["items"]) == 1  # nothing stored
        # The same spec again is the owner's study (nothing added); another owner has a quota of his own.
        again = client.post("/api/v1/studies", json=http_study(ref, realizations=4), headers=alice)
        assert (again.status_code, again.json()["id"]) == (202, first["id"])
        submit(client, {"X-API-Key": bob}, http_study(ref, realizations=4))
        # A study larger than the whole quota can never fit: 422 naming realizations.
        big = client.post("/api/v1/studies", json=http_study(ref, realizations=6), headers=alice)
        assert big.status_code == 422, big.text
        assert [e["field"] for e in big.json()["errors"]] == ["realizations"]
        # Once the first study is ridden its rides no longer count.
        archive = client.app.state.archive
        archive.complete_run(archive.claim_next("w", study_id=first["id"]).id, {"realizations": 2})
        submit(client, alice, http_study(ref, realizations=1))  # 6 left + 2 = 8
        assert client.post("/api/v1/studies", json=http_study(ref, realizations=2), headers=alice).json()["usage"] == 8
        work(archive, study_id=first["id"])
        submit(client, alice, http_study(ref, realizations=2))  # 2 + 4 = 6
